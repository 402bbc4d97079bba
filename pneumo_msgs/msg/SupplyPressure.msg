# Supply conditions delivered to one actuation unit at its directional-valve inlet (p_s, T_s of
# the paper's Eq. 13), published by the machine's distribution node.
#
# The samples are evenly spaced: sample i (0-based, n samples) is at time
#   header.stamp - (n - 1 - i) * sample_period
# All arrays have the same length n >= 1; a consumer holds the last value until the next
# message.

std_msgs/Header header        # stamp: model time of the last sample; frame_id: unused

string machine                # machine name, as in the plant configuration
string unit                   # actuation unit name

float64 sample_period         # [s] spacing of the samples; 0 if n = 1
float64[] pressure            # p_s [Pa abs]
float64[] temperature         # T_s [K]
