# State of a machine's air distribution: regulator, vessel and in-machine pipes (the paper's
# Section 4.2). NaN for a quantity the supply model does not have (an ideal supply has no
# vessel).

std_msgs/Header header        # stamp: model time; frame_id: unused

string machine                # machine name

# Supply models
uint8 MODEL_IDEAL = 0         # constant p_s at every directional valve
uint8 MODEL_EXTENDED = 1      # regulator, MacCormack pipe lines and vessel
uint8 model

float64 inlet_pressure        # p_d at the regulator inlet (section C_n) [Pa abs]
float64 regulator_pressure    # p_dn at the regulator outlet [Pa abs]
float64 vessel_pressure       # [Pa abs]
float64 vessel_temperature    # [K]
float64 inlet_mass_flow       # [kg/s] into the machine through the regulator (section C_n)
float64 cumulative_inlet_mass # [kg] net mass into the machine since start
float64 stored_mass           # [kg] air held in the vessel and the machine's pipes

string[] units                # actuation units served; parallel to the arrays below
float64[] unit_supply_pressure     # p_s at each unit's directional valve [Pa abs]
float64[] unit_cumulative_mass     # [kg] cumulative draw of each unit, as last received
