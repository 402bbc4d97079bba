# Air drawn by one actuation unit through its directional-valve supply port (section E of the
# paper's Figure 1), as samples of the CUMULATIVE mass: a lost message loses no mass, the next
# message carries the running total. Mass flowing back into the supply counts negative.
#
# The samples are evenly spaced: sample i (0-based, n samples) is at time
#   header.stamp - (n - 1 - i) * sample_period
# so the last sample is at header.stamp. All arrays have the same length n >= 1.

std_msgs/Header header        # stamp: model time of the last sample; frame_id: unused

string machine                # machine name, as in the plant configuration
string unit                   # actuation unit name
uint32 cycle_index            # work cycle of the last sample (0 before the first cycle)

float64 sample_period         # [s] spacing of the samples; 0 if n = 1
float64[] cumulative_mass     # [kg] net mass drawn at section E since the unit started
float64[] mass_flow           # [kg/s] instantaneous net mass flow at section E; NaN if unknown
