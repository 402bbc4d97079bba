# State of the plant's compressed-air supply unit (ISO 1217 specific power at the actual
# operating point, the paper's Eq. 25-30).

std_msgs/Header header        # stamp: time of this state; frame_id: unused

string name                   # compressor name, as in the plant configuration

float64 delivery_pressure     # operating delivery pressure [Pa abs]
float64 inlet_pressure        # p_1 [Pa abs]
float64 inlet_temperature     # T_1 [K]
float64 inlet_density         # rho_1 [kg/m^3]
float64 specific_power        # P_spec [J/m^3] at the delivery pressure, inlet conditions
float64 specific_energy       # e_m = P_spec / rho_1 [J/kg]

float64 mass_flow             # [kg/s] mass the plant draws, averaged over averaging_window
float64 electrical_power      # [W] = e_m * mass_flow
float64 averaging_window      # [s]
float64 cumulative_mass       # [kg] since start, summed over every actuation unit
float64 cumulative_energy     # [J] since start
float64 cumulative_energy_kwh # [kWh] since start

string[] stale_units          # units whose draw stopped arriving (liveliness lost, or the unit
                              # stopped); their mass so far is kept in the totals
