# pneumo-twin default plant: the test rig of the reference paper, one machine, three actuation
# units (one per load case A, B, C of the paper's Section 3).
#
# Units: SI everywhere, pressures ABSOLUTE in Pa. A value may also be written with a unit as a
# string ("25 mm", "6 bar(g)", "9.6 L"). The schema is documented in docs/configuration.md and
# in pneumo_twin/models/parameters.py (one dataclass per mapping).
#
# Values marked "assumed" are not stated in the paper; they are physically plausible choices.
# Values marked "calibrated" reproduce the paper's case A (Tables 2-7: every E_c within 0.7 %,
# every t_r within 2 %); docs/calibration.md gives the method, the residuals and what the
# paper leaves open, and scripts/calibrate_case_a.py reruns the fit. The units share
# cylinder, valves, friction and moving mass (one rig); the load case sets the rest.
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
      # p_s (calibrated): Table 2's fully discharged chamber-beta masses 1.26 / 1.24 / 1.23 g at
      # s_es = 0 / 10 / 20 % are [p_s V_cb(0) - p_a V_cb,min] / (R T) only for p_s in
      # [6.244e5, 6.255e5] Pa abs; 6.25e5 (5.24 bar(g)) is the middle.
      supply_pressure: 6.25e+5  # p_s of the ideal (DTVA) supply [Pa abs] (calibrated)
      supply_temperature: 293.15  # T_s [K]
      regulator:
        set_pressure: 6.25e+5   # [Pa abs]: the calibrated p_s at no flow
        sonic_conductance: 2.0e-7       # [m^3/(s Pa)] (assumed)
        critical_pressure_ratio: 0.3
        relief_sonic_conductance: 1.0e-9
        proportional_band: 2.0e+4       # [Pa]
        time_constant: 5.0e-3           # [s]
      inlet_pipe: {length: 8.0, inner_diameter: 0.025}   # regulator -> vessel
      vessel: {volume: 9.6e-3, heat_exchange: isothermal}
      # inlet and supply pipes (assumed): wall at ambient, natural and mild forced convection
      supply_pipe_heat_exchange: {mode: convective, heat_transfer_coefficient: 20.0}  # [W/(m^2 K)]
      supply_pipe_friction: blasius     # smooth tubes; haaland uses each pipe's roughness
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
          load: &load_rig
            # 0.4 kg payload (paper Section 3) + 0.35 kg carriage (assumed): the paper's E_c
            # do not pin M (the fit is flat from 0.6 to 1.2 kg), so it stays at this value.
            moving_mass: 0.75           # [kg] (assumed)
            # Friction (calibrated on case A, Tables 2/4/6): the tables pin about 20 N at
            # 0.55 m/s and prefer a viscous-dominated law; F_c is held at its plausible lower
            # bound for a sealed piston and cover band.
            coulomb_friction: 5.0       # [N] (calibrated, at its lower bound)
            viscous_friction: 28.0      # [N s/m] (calibrated)
            incline_deg: 0.0            # horizontal
          directional_valve:            # Metal Work SOV 35 SOB 00, all ways alike
            sonic_conductance: 4.4043e-8  # [m^3/(s Pa)]
            critical_pressure_ratio: 0.27
            subsonic_index: 0.5
          # Check valves: cracking pressure 0, so the refilled chamber returns to p_s as the
          # paper's Figure 7b shows (with Eq. 12 and 0.2 bar it would stay 0.2 bar below p_s;
          # the always-open orifice in parallel, orifice_in_parallel=True, refills it only in
          # part within the stop at the narrow regulations). C and b assumed.
          throttle_alpha:               # PNEUMAX 6.01.18N, meters the backward stroke
            check_valve: &check_valve {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                                       cracking_pressure: 0.0}
            # backward regulation, constant within a case (paper Section 3); assumed equal to
            # the forward regulation of the 1 m/s label (C_eq = 5.55e-9 m^3/(s Pa))
            orifice: {sonic_conductance: 5.55e-9, critical_pressure_ratio: 0.3}
          throttle_beta:                # meters the forward stroke; set by the v_p target
            check_valve: *check_valve
            orifice: {critical_pressure_ratio: 0.3}
          pipe_alpha: {length: 0.6, inner_diameter: 0.004}   # 6 mm OD tube, 4 mm ID (assumed)
          pipe_beta: {length: 0.6, inner_diameter: 0.004}
          supply_pipe: {length: 2.40, inner_diameter: 0.008}  # vessel -> directional valve
          heat_exchange: {mode: isothermal}   # the paper's Section 3
          work_cycle:                   # A_331: s_es = 20 %, v_p = 1 m/s, t_d = 0.1 s
            # The target regulates throttle beta to a SIMULATED peak of 1 m/s. The paper's
            # A_331 instead sets the orifice from the label (C_eq = 5.55e-9 m^3/(s Pa) per m/s,
            # pneumo_twin/models/paper_cases.py) and peaks at 1.18 m/s.
            end_stop_pct: 20.0          # [%]
            forward_velocity_target: 1.0  # v_p [m/s]
            dwell_time: 0.1             # t_d [s]
            stop_time: 0.1              # t_s [s], the paper's 0.1 s for every cycle
        - <<: *unit_a
          name: unit_b
          load_case: B                  # vertical: gravity opposes the forward stroke
          load:
            <<: *load_rig
            incline_deg: 90.0
          throttle_alpha:               # tighter: controlled payload descent (assumed)
            check_valve: *check_valve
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
            <<: *load_rig
            forces:
              - {force: 100.0, start_fraction: 0.3, end_fraction: 1.0, during: forward}
          work_cycle:                   # C_231: s_es = 10 %, v_p = 0.2 m/s, t_d = 0.1 s
            end_stop_pct: 10.0
            forward_velocity_target: 0.2
            dwell_time: 0.1
            stop_time: 0.1
