# pneumo-twin example plant: a small factory of 4 machines and 41 actuation units of three
# sizes and the paper's three load cases (A: horizontal, inertia only; B: vertical, gravity
# against the forward stroke; C: a resistant force over the last part of the forward stroke).
#
#   scripts/run config/examples/factory_4_machines.yaml
#
# runs it live (a table of every completed cycle, grouped per machine, and the report).
# Cylinders and valves are catalogue-like (ISO 6432 16 mm, ISO 15552 32/40 mm); the values
# marked "assumed" are plausible choices, not measurements of a real machine. The machines
# hold their supply pressure with the ideal supply model (a regulator on each machine, stiff
# enough that p_s stays put); `supply_model: extended` gives a machine the regulator, vessel
# and MacCormack pipes of the paper's Section 4.2, at a CPU cost per unit about 20 to 40
# times the ideal supply's in the live twin (docs/interface.md, "Capacity").
#
# SI units, pressures absolute in Pa (see docs/configuration.md).
plant:
  name: example-factory
  ambient: {pressure: 101325.0, temperature: 293.15}
  distribution_pressure: 8.0e+5         # p_d [Pa abs]
  accounting: supply_port
  compressor:
    name: plant compressor (the default plant's, synthetic record)
    inlet_pressure: 101325.0
    inlet_temperature: 293.15
    specific_power:
      mode: tank_filling
      record: ../../records/tank_filling_synthetic.csv   # relative to this file
      tank_volume: 0.7
      window: 60.0
  operation: {shift_hours: 8.0, hours_per_year: 4000.0}
  machines:
    - name: assembly
      supply_model: ideal
      supply_pressure: 6.25e+5          # [Pa abs]
      supply_temperature: 293.15
      units:
        - &small_a                      # ISO 6432, 16 mm bore, 100 mm stroke, pick and place
          name: gripper_01
          load_case: A
          cylinder: {bore: 0.016, max_stroke: 0.100, rod_diameter: 0.006,
                     dead_volume_alpha: 4.0e-6, dead_volume_beta: 4.0e-6}   # (assumed)
          load: &small_load {moving_mass: 0.3, coulomb_friction: 4.0, viscous_friction: 15.0,
                             incline_deg: 0.0}                              # (assumed)
          directional_valve: &small_valve {sonic_conductance: 1.2e-8,
                                           critical_pressure_ratio: 0.3, subsonic_index: 0.5}
          throttle_alpha: &small_throttle
            check_valve: {sonic_conductance: 1.0e-8, critical_pressure_ratio: 0.3,
                          cracking_pressure: 0.0}
            orifice: {sonic_conductance: 2.0e-9, critical_pressure_ratio: 0.3}
          throttle_beta:
            check_valve: {sonic_conductance: 1.0e-8, critical_pressure_ratio: 0.3,
                          cracking_pressure: 0.0}
            orifice: {critical_pressure_ratio: 0.3}        # set by the velocity target
          pipe_alpha: &small_pipe {length: 0.5, inner_diameter: 0.004}
          pipe_beta: *small_pipe
          heat_exchange: {mode: isothermal}
          work_cycle: &small_cycle {end_stop_pct: 10.0, forward_velocity_target: 0.5,
                                    dwell_time: 0.15, stop_time: 0.2}
        - {<<: *small_a, name: gripper_02}
        - {<<: *small_a, name: gripper_03}
        - {<<: *small_a, name: gripper_04, work_cycle: {<<: *small_cycle, dwell_time: 0.3}}
        - &small_b
          <<: *small_a
          name: lifter_01
          load_case: B
          load: {<<: *small_load, moving_mass: 0.8, incline_deg: 90.0}
        - {<<: *small_b, name: lifter_02}
        - {<<: *small_b, name: lifter_03}
        - &small_c
          <<: *small_a
          name: press_01
          load_case: C
          load:
            <<: *small_load
            forces: [{force: 40.0, start_fraction: 0.5, end_fraction: 1.0, during: forward}]
          work_cycle: {<<: *small_cycle, forward_velocity_target: 0.4}
        - {<<: *small_c, name: press_02}
        - {<<: *small_c, name: press_03}
    - name: packaging
      supply_model: ideal
      supply_pressure: 6.0e+5
      supply_temperature: 293.15
      units:
        - &medium_a                     # the default plant's rig: 25 mm bore, 300 mm stroke
          name: pusher_01
          load_case: A
          cylinder: {bore: 0.025, max_stroke: 0.300, rod_diameter: 0.0,
                     dead_volume_alpha: 2.70e-5, dead_volume_beta: 2.70e-5}
          load: &medium_load {moving_mass: 0.75, coulomb_friction: 5.0, viscous_friction: 28.0,
                              incline_deg: 0.0}
          directional_valve: &medium_valve {sonic_conductance: 4.4043e-8,
                                            critical_pressure_ratio: 0.27, subsonic_index: 0.5}
          throttle_alpha:
            check_valve: &medium_check {sonic_conductance: 3.0e-8, critical_pressure_ratio: 0.3,
                                        cracking_pressure: 0.0}
            orifice: {sonic_conductance: 5.55e-9, critical_pressure_ratio: 0.3}
          throttle_beta:
            check_valve: *medium_check
            orifice: {critical_pressure_ratio: 0.3}
          pipe_alpha: &medium_pipe {length: 0.6, inner_diameter: 0.004}
          pipe_beta: *medium_pipe
          heat_exchange: {mode: isothermal}
          work_cycle: &medium_cycle {end_stop_pct: 20.0, forward_velocity_target: 1.0,
                                     dwell_time: 0.1, stop_time: 0.1}
        - {<<: *medium_a, name: pusher_02}
        - {<<: *medium_a, name: pusher_03}
        - {<<: *medium_a, name: pusher_04, work_cycle: {<<: *medium_cycle, dwell_time: 0.5}}
        - {<<: *medium_a, name: pusher_05, work_cycle: {<<: *medium_cycle,
                                                       forward_velocity_target: 0.5}}
        - &medium_b
          <<: *medium_a
          name: elevator_01
          load_case: B
          load: {<<: *medium_load, incline_deg: 90.0}
          throttle_alpha:
            check_valve: *medium_check
            orifice: {sonic_conductance: 2.5e-9, critical_pressure_ratio: 0.3}
          work_cycle: {<<: *medium_cycle, end_stop_pct: 0.0}
        - {<<: *medium_b, name: elevator_02}
        - {<<: *medium_b, name: elevator_03}
        - &medium_c
          <<: *medium_a
          name: sealer_01
          load_case: C
          load:
            <<: *medium_load
            forces: [{force: 100.0, start_fraction: 0.3, end_fraction: 1.0, during: forward}]
          work_cycle: {<<: *medium_cycle, end_stop_pct: 10.0, forward_velocity_target: 0.2}
        - {<<: *medium_c, name: sealer_02}
        - {<<: *medium_c, name: sealer_03}
    - name: palletizer
      supply_model: ideal
      supply_pressure: 6.5e+5
      supply_temperature: 293.15
      units:
        - &large_a                      # ISO 15552, 40 mm bore, 200 mm stroke (assumed)
          name: shifter_01
          load_case: A
          cylinder: {bore: 0.040, max_stroke: 0.200, rod_diameter: 0.016,
                     dead_volume_alpha: 3.0e-5, dead_volume_beta: 3.0e-5}
          load: &large_load {moving_mass: 4.0, coulomb_friction: 20.0, viscous_friction: 80.0,
                             incline_deg: 0.0}
          directional_valve: &large_valve {sonic_conductance: 8.0e-8,
                                           critical_pressure_ratio: 0.3, subsonic_index: 0.5}
          throttle_alpha:
            check_valve: &large_check {sonic_conductance: 6.0e-8, critical_pressure_ratio: 0.3,
                                       cracking_pressure: 0.0}
            orifice: {sonic_conductance: 1.2e-8, critical_pressure_ratio: 0.3}
          throttle_beta:
            check_valve: *large_check
            orifice: {critical_pressure_ratio: 0.3}
          pipe_alpha: &large_pipe {length: 1.0, inner_diameter: 0.006}
          pipe_beta: *large_pipe
          heat_exchange: {mode: isothermal}
          work_cycle: &large_cycle {end_stop_pct: 10.0, forward_velocity_target: 0.5,
                                    dwell_time: 0.3, stop_time: 0.3}
        - {<<: *large_a, name: shifter_02}
        - {<<: *large_a, name: shifter_03}
        - {<<: *large_a, name: shifter_04}
        - &large_b
          <<: *large_a
          name: hoist_01
          load_case: B
          load: {<<: *large_load, moving_mass: 8.0, incline_deg: 90.0}
          work_cycle: {<<: *large_cycle, forward_velocity_target: 0.3}
        - {<<: *large_b, name: hoist_02}
        - &large_c
          <<: *large_a
          name: clamp_01
          load_case: C
          load:
            <<: *large_load
            forces: [{force: 250.0, start_fraction: 0.6, end_fraction: 1.0, during: forward}]
          work_cycle: {<<: *large_cycle, forward_velocity_target: 0.6}
        - {<<: *large_c, name: clamp_02}
        - {<<: *large_c, name: clamp_03}
        - {<<: *large_c, name: clamp_04}
    - name: test_bench
      supply_model: ideal
      supply_pressure: 6.25e+5
      supply_temperature: 293.15
      units:
        - {<<: *small_a, name: probe_01}
        - {<<: *small_a, name: probe_02}
        - {<<: *small_b, name: probe_03}
        - {<<: *medium_a, name: slide_01}
        - {<<: *medium_b, name: slide_02}
        - {<<: *medium_c, name: slide_03}
        - {<<: *large_a, name: ram_01}
        - {<<: *large_b, name: ram_02}
        - {<<: *large_c, name: ram_03}
        - {<<: *large_c, name: ram_04}
