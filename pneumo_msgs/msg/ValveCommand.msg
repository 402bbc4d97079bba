# Command of the 5/2 directional valve of one actuation unit (the logical signal u of the
# paper's Eq. 13), sent by the machine controller. This is the twin's input interface: a real
# controller publishes it on /<machine>/<unit>/valve_command.
#
# A command holds until the next one; the actuation unit applies it at header.stamp (or on
# arrival, if that stamp is already past).

std_msgs/Header header        # stamp: time the command takes effect; frame_id: unused

string unit                   # actuation unit name, as in the plant configuration

# Valve positions
uint8 RETRACT = 0             # u <= 0: chamber beta supplied, chamber alpha to exhaust (backward)
uint8 EXTEND = 1              # u > 0: chamber alpha supplied, chamber beta to exhaust (forward)
uint8 command                 # RETRACT or EXTEND

uint32 cycle_index            # work-cycle counter of the controller, incremented at each EXTEND
                              # that starts a new cycle; 0 when the controller does not count
