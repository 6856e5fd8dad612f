# Which element of the flight's library does each action of a crew procedure (`ground procedure
# import`): its type and params, "{field}" filled from the step's own fields (a whole "{field}"
# keeps the field's type). `fields` are the step fields the action needs. An action not listed
# here has no robotic task: the import names the step and leaves it out.
actions:
  go to:
    type: supervised_step
    fields: [slot]
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: "{slot}", stand_off: [0.5, -0.25, 180.0], reach_top_m: 1.20}
  locate:
    type: wait_for_templates
    fields: [objects]
    params: {objects: "{objects}", timeout_s: 20.0}
  position at:
    type: supervised_step
    fields: [object]
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: "{object}", stand_off: [0.825, -0.25, 180.0], max_move_m: 0.5,
                       reach_top_m: 1.23}
  release:
    type: recovering_step
    fields: [object]
    params:
      plan_type: plan_step
      plan_params: {step: press, object: "{object}", waypoint_set: press_button, alternates: [press_button_from_above]}
      execute_type: execute_step
      execute_params: {step: press}
      check_type: verify_moved
      check_params: {object: "{object}", step: press, min_move_m: 0.05, vanish_ok: true}
      look_type: verify_moved
      look_params: {object: "{object}", step: press, min_move_m: 0.05, vanish_ok: true}
      recover_type: tactile_search
      recover_params: {step: press, waypoint_set: probe_button, alternates: [probe_button_from_above], rings: 3,
                       max_probes: 27, time_budget_s: 150, deeper_m: [0.004, 0.008, 0.012]}
  tare wrist:
    type: tare_wrist
    params: {side: right}
  grasp:
    type: supervised_step
    fields: [object]
    params:
      plan_type: plan_step
      plan_params: {step: grasp, object: "{object}", waypoint_set: front_handle_right, last: 1, fresh_s: 1.5}
      execute_type: execute_step
      execute_params: {step: grasp}
      check_type: verify_held
      check_params: {side: right}
  pull out:
    type: supervised_step
    fields: [object]
    params:
      execute_type: pull_near_object
      execute_params: {station: pull_out, object: "{object}", reference_step: grasp, stand_off: [1.125, -0.25, 180.0],
                       reach_top_m: 1.23, template: "{object}", waypoint_set: front_handle_right}
      check_type: verify_moved
      check_params: {object: "{object}", step: grasp, min_move_m: 0.2, axis: [1.0, 0.0, 0.0], axis_frame: object}
  verify held:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: right}
      max_check_retries: 0
  lift:
    type: supervised_step
    fields: [object]
    params:
      plan_type: plan_hand_line
      plan_params: {step: lift, side: right, offset: [0.0, 0.0, 0.15], holding: "{object}", force_max: 150.0,
                    tolerance_m: 0.08, tolerance_deg: 15.0}
      execute_type: execute_step
      execute_params: {step: lift}
      check_type: verify_held
      check_params: {side: right}
      max_check_retries: 0
  carry clear:
    type: supervised_step
    fields: [object, slot]
    params:
      execute_type: move_near_object
      execute_params: {station: carry_clear, object: "{object}", reference_step: grasp, stand_off: [1.625, -0.25, 180.0],
                       reach_top_m: 1.23, speed: 0.4, square_to: "{slot}", turn_about: [0.17, 0.0]}
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
