# State of one pneumatic actuation unit: the 10 states of the paper's model (Eq. 16) and the
# valve-way mass flows, as integrated by the twin (or measured on a machine).
#
# Pressures are ABSOLUTE [Pa]. Position x is 0 at the rear end-stop and grows in the forward
# direction (chamber alpha pushes forward, chamber beta pushes back). A value that is not known
# (not measured) is NaN.

std_msgs/Header header        # stamp: model time of this sample; frame_id: unused

string unit                   # actuation unit name, as in the plant configuration
uint32 cycle_index            # work cycle this sample belongs to (0 before the first cycle)

# Work-cycle phases
uint8 PHASE_UNKNOWN = 0
uint8 PHASE_FORWARD = 1       # forward motion (valve EXTEND, piston not yet at the front stop)
uint8 PHASE_DWELL = 2         # at the front end-stop, valve still EXTEND
uint8 PHASE_BACKWARD = 3      # backward motion (valve RETRACT, piston not yet at the rear stop)
uint8 PHASE_STOP = 4          # at the rear end-stop, valve still RETRACT
uint8 phase

uint8 valve_command           # ValveCommand.RETRACT or ValveCommand.EXTEND, as applied

float64 position              # x [m], in [0, configured stroke]
float64 velocity              # v [m/s], positive forward

float64 chamber_alpha_pressure     # p_c,alpha [Pa abs]
float64 chamber_beta_pressure      # p_c,beta [Pa abs]
float64 pipe_alpha_pressure        # p_p,alpha [Pa abs]
float64 pipe_beta_pressure         # p_p,beta [Pa abs]
float64 chamber_alpha_temperature  # T_c,alpha [K]
float64 chamber_beta_temperature   # T_c,beta [K]
float64 pipe_alpha_temperature     # T_p,alpha [K]
float64 pipe_beta_temperature      # T_p,beta [K]

float64 valve_alpha_mass_flow      # q_dv,alpha [kg/s], positive from the directional valve into
                                   # pipe alpha (supply or ambient back-flow), negative out of it
float64 valve_beta_mass_flow       # q_dv,beta [kg/s], same convention on side beta
float64 throttle_alpha_mass_flow   # q_tv,alpha [kg/s], positive into chamber alpha (Eq. 12)
float64 throttle_beta_mass_flow    # q_tv,beta [kg/s], positive into chamber beta

float64 supply_pressure            # p_s [Pa abs] applied at the directional valve inlet
float64 supply_temperature         # T_s [K]
