"""``python -m pneumo_twin`` runs the ``pneumo-twin`` command."""

import sys

from pneumo_twin.cli import main

sys.exit(main())
