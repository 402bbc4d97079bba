# pneumo-twin default plant: the test rig of the reference paper, one machine, three actuation
# units (one per load case A, B, C of the paper's Section 3).
#
# Units: SI everywhere, pressures ABSOLUTE in Pa. A value may also be written with a unit as a
# string ("25 mm", "6 bar(g)", "9.6 L"). The schema is documented in docs/configuration.md and
# in pneumo_twin/models/parameters.py (one dataclass per mapping).
#
# Values marked "assumed" are not stated in the paper; they are physically plausible choices
# that the case-A calibration (issue 4) may refine.
plant:
  name: paper-test-rig
  ambient:
    pressure: 101325.0          # p_a [Pa abs]
    temperature: 293.15         # T_a [K]
  distribution_pressure: 8.0e+5 # p_d at the compressor delivery [Pa abs] (assumed)
  accounting: supply_port       # air mass per cycle drawn at the valve inlet (section E)
  compressor:
    name: Shamal K25/200
    inlet_pressure: 101325.0    # p_1 [Pa abs]
    inlet_temperature: 293.15   # T_1 [K]
    specific_power:
      # ISO 1217 tailored to the operating point (paper Eq. 25-29) from a tank-filling record.
      # The shipped record is SYNTHETIC (see its header): its compressor model gives
      # e_m = 405.2 kJ/kg at p_d = 8 bar abs, the value behind the paper's tables (405.1).
      mode: tank_filling
      record: ../records/tank_filling_synthetic.csv   # relative to this file
      tank_volume: 0.7          # [m^3]
      window: 60.0              # [s] local-regression window of dp/dt
  operation:
    shift_hours: 8.0            # [h]
    hours_per_year: 4000.0      # [h]
  machines:
    - name: machine_1
      supply_model: extended    # regulator -> pipe -> vessel -> pipes (paper Section 4.2)
      supply_pressure: 7.1e+5   # p_s for the ideal supply [Pa abs] (assumed)
      supply_temperature: 293.15  # T_s [K]
      regulator:
        set_pressure: 7.1e+5    # [Pa abs]
        sonic_conductance: 2.0e-7       # [m^3/(s Pa)] (assumed)
        critical_pressure_ratio: 0.3
        relief_sonic_conductance: 1.0e-9
        proportional_band: 2.0e+4       # [Pa]
        time_constant: 5.0e-3           # [s]
      inlet_pipe: {length: 8.0, inner_diameter: 0.025}   # regulator -> vessel
      vessel: {volume: 9.6e-3, heat_exchange: isothermal}
      units:
        - &unit_a
          name: unit_a
          load_case: A                  # horizontal pick and place, inertia only
          cylinder:                     # FESTO DGPL-25-300 rodless linear drive
            bore: 0.025                 # [m]
            max_stroke: 0.300           # s_max [m]
            rod_diameter: 0.0           # rodless
            dead_volume_alpha: 2.70e-5  # [m^3]; V_cbeta,min of the paper's t_r tables
            dead_volume_beta: 2.70e-5   # [m^3]
          load:
            moving_mass: 0.75           # 0.4 kg payload + 0.35 kg carriage [kg] (assumed)
            coulomb_friction: 10.0      # [N] (assumed)
            viscous_friction: 5.0       # [N s/m] (assumed)
            incline_deg: 0.0            # horizontal
          directional_valve:            # Metal Work SOV 35 SOB 00, all ways alike
            sonic_conductance: 4.4043e-8  # [m^3/(s Pa)]
            critical_pressure_ratio: 0.27
            subsonic_index: 0.5
          throttle_alpha:               # PNEUMAX 6.01.18N, meters the backward stroke
            check_valve: {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                          cracking_pressure: 2.0e+4}
            orifice: {sonic_conductance: 5.55e-9, critical_pressure_ratio: 0.3}
          throttle_beta:                # meters the forward stroke; set by the v_p target
            check_valve: {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                          cracking_pressure: 2.0e+4}
            orifice: {critical_pressure_ratio: 0.3}
          pipe_alpha: {length: 0.6, inner_diameter: 0.004}   # 6 mm OD tube (assumed 4 mm ID)
          pipe_beta: {length: 0.6, inner_diameter: 0.004}
          supply_pipe: {length: 2.40, inner_diameter: 0.008}  # vessel -> directional valve
          heat_exchange: {mode: isothermal}
          work_cycle:                   # A_331: s_es = 20 %, v_p = 1 m/s, t_d = 0.1 s
            end_stop_pct: 20.0          # [%]
            forward_velocity_target: 1.0  # v_p [m/s]
            dwell_time: 0.1             # t_d [s]
            stop_time: 0.1              # t_s [s]
        - <<: *unit_a
          name: unit_b
          load_case: B                  # vertical: gravity opposes the forward stroke
          load:
            moving_mass: 0.75
            coulomb_friction: 10.0
            viscous_friction: 5.0
            incline_deg: 90.0
          throttle_alpha:               # tighter: controlled payload descent
            check_valve: {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                          cracking_pressure: 2.0e+4}
            orifice: {sonic_conductance: 2.5e-9, critical_pressure_ratio: 0.3}
          work_cycle:                   # B_131: s_es = 0 %, v_p = 1 m/s, t_d = 0.1 s
            end_stop_pct: 0.0
            forward_velocity_target: 1.0
            dwell_time: 0.1
            stop_time: 0.1
        - <<: *unit_a
          name: unit_c
          load_case: C                  # 100 N resistant force from 30 % of the stroke
          load:
            moving_mass: 0.75
            coulomb_friction: 10.0
            viscous_friction: 5.0
            incline_deg: 0.0
            forces:
              - {force: 100.0, start_fraction: 0.3, end_fraction: 1.0, during: forward}
          work_cycle:                   # C_231: s_es = 10 %, v_p = 0.2 m/s, t_d = 0.1 s
            end_stop_pct: 10.0
            forward_velocity_target: 0.2
            dwell_time: 0.1
            stop_time: 0.1
