# Electrical energy at the compressor per machine cycle, per actuation unit and for the machine.
# A machine cycle closes when every unit of the machine has reported a new cycle.
# Parallel arrays: units, unit_cycle_index, unit_air_mass and unit_energy have the same length.

std_msgs/Header header        # stamp: model time at which the machine cycle closed

string machine                # machine name
uint32 cycle_index            # machine cycle counter, 1 for the first
float64 period                # [s] duration of the machine cycle

string[] units                # actuation unit names
uint32[] unit_cycle_index     # the cycle of each unit counted in this machine cycle
float64[] unit_air_mass       # [kg] air mass of each unit in the cycle (configured accounting)
float64[] unit_energy         # [J] electrical energy of each unit, E_c

float64 air_mass              # [kg] sum over the units
float64 energy                # [J] sum over the units
float64 average_power         # [W] energy / period
