# A plant of two small machines for the tests across hosts (tests/hosts/): machine_a with two
# actuation units, machine_b with one, on the ideal supply (constant p_s), so that each
# machine's process costs little CPU. The units are the paper's rig units A and B (see
# config/plant.yaml for where each value comes from); the compressor's specific power is a
# constant (the paper's e_m = 405.1 kJ/kg at 8 bar abs is P_spec / rho_1, rho_1 = 1.2041 kg/m^3).
plant:
  name: two-hosts
  ambient: {pressure: 101325.0, temperature: 293.15}
  distribution_pressure: 8.0e+5   # [Pa abs]
  accounting: supply_port
  compressor:
    name: test compressor
    inlet_pressure: 101325.0      # [Pa abs]
    inlet_temperature: 293.15     # [K]
    specific_power: {mode: constant, specific_power: 4.878e+5}   # [J/m^3] at the inlet
  machines:
    - name: machine_a
      supply_model: ideal
      supply_pressure: 6.25e+5    # [Pa abs]
      supply_temperature: 293.15  # [K]
      units:
        - &unit_a
          name: unit_a
          load_case: A
          cylinder: {bore: 0.025, max_stroke: 0.300, rod_diameter: 0.0,
                     dead_volume_alpha: 2.70e-5, dead_volume_beta: 2.70e-5}
          load: &load_rig {moving_mass: 0.75, coulomb_friction: 5.0, viscous_friction: 28.0,
                           incline_deg: 0.0}
          directional_valve: {sonic_conductance: 4.4043e-8, critical_pressure_ratio: 0.27,
                              subsonic_index: 0.5}
          throttle_alpha:
            check_valve: &check_valve {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                                       cracking_pressure: 0.0}
            orifice: {sonic_conductance: 5.55e-9, critical_pressure_ratio: 0.3}
          throttle_beta:
            check_valve: *check_valve
            orifice: {critical_pressure_ratio: 0.3}
          pipe_alpha: {length: 0.6, inner_diameter: 0.004}
          pipe_beta: {length: 0.6, inner_diameter: 0.004}
          supply_pipe: {length: 2.40, inner_diameter: 0.008}
          heat_exchange: {mode: isothermal}
          work_cycle: {end_stop_pct: 20.0, forward_velocity_target: 1.0, dwell_time: 0.1,
                       stop_time: 0.1}
        - <<: *unit_a
          name: unit_b
          load_case: B
          load: {<<: *load_rig, incline_deg: 90.0}
          throttle_alpha:
            check_valve: *check_valve
            orifice: {sonic_conductance: 2.5e-9, critical_pressure_ratio: 0.3}
          work_cycle: {end_stop_pct: 0.0, forward_velocity_target: 1.0, dwell_time: 0.1,
                       stop_time: 0.1}
    - name: machine_b
      supply_model: ideal
      supply_pressure: 6.25e+5
      supply_temperature: 293.15
      units:
        - <<: *unit_a
          name: unit_a
