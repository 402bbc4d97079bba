# Electrical energy of the whole plant: the latest cycle of every machine and the running totals
# at the compressor.

std_msgs/Header header        # stamp: time of this report

pneumo_msgs/MachineEnergy[] machines  # latest closed cycle of each machine

float64 energy_per_hour       # [J/h] at the current cycle rates, summed over the machines
float64 average_power         # [W] plant average electrical power for the actuators
float64 cumulative_mass       # [kg] since start
float64 cumulative_energy     # [J] since start
float64 cumulative_energy_kwh # [kWh] since start
