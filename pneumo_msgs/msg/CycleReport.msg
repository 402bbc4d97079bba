# Report of one completed work cycle of an actuation unit: the air mass it consumed and the
# electrical energy at the compressor that restores it (the paper's Eq. 30-31), beside the
# traditional steady-state estimate (chambers and pipes fully charged and discharged).
#
# Published once per cycle, at the start of the next cycle (the next EXTEND). Masses [kg],
# energies [J], times [s], pressures ABSOLUTE [Pa]. NaN when a quantity is not defined (for
# instance t_r when the piston never reached the front end-stop).

std_msgs/Header header        # stamp: model time at the end of the cycle; frame_id: unused

string machine                # machine name
string unit                   # actuation unit name
uint32 cycle_index            # 1 for the first complete cycle

builtin_interfaces/Time cycle_start  # model time at which the cycle began (EXTEND)
float64 period                # cycle duration [s]

# Accounting of the air mass m_c
# drawn at section E:
string ACCOUNTING_SUPPLY_PORT="supply_port"
# discharged by chamber beta, the accounting behind the paper's tables:
string ACCOUNTING_CHAMBER_BETA="chamber_beta_discharge"
string accounting             # which of the masses below is air_mass
float64 air_mass              # m_c [kg] per the accounting
float64 supply_port_mass      # [kg] net mass drawn at section E during the cycle
float64 chamber_alpha_discharge_mass  # [kg] mass leaving chamber alpha while it discharges:
                                      # from the backward switch to the end of the cycle
float64 chamber_beta_discharge_mass   # [kg] mass leaving chamber beta while it discharges:
                                      # from the forward switch to the backward switch

float64 specific_energy       # e_m = P_spec / rho_1 [J/kg] at the compressor's operating point
float64 energy                # E_c = e_m m_c [J]
float64 steady_state_energy   # E_ss [J], same accounting, full charge and discharge
float64 energy_ratio          # E_r = E_c / E_ss [-]
float64 tau_pbeta             # reference discharge time constant (Eq. 33) [s]
float64 time_ratio            # t_r = t_d / tau_pbeta [-]

# Phase durations [s] and motion figures
float64 forward_motion_time   # EXTEND to front end-stop contact
float64 dwell_time            # front end-stop contact to RETRACT
float64 backward_motion_time  # RETRACT to rear end-stop contact
float64 stop_time             # rear end-stop contact to the next EXTEND
float64 max_forward_velocity  # v_p [m/s]
float64 residual_beta_pressure  # p_c,beta at the end of the dwell [Pa abs]
