# The teleoperation baseline's steps (`step NAME`): the mission's pieces, commanded one at a time
# from the ground, each one element of the flight's library with its params ("$slot": the bay
# the step command names, as the mission's command does). Unlike the mission's steps they carry
# no check or recovery of their own: the operator looks after each one.
steps:
  move_to_rack:
    type: move_near_object
    params: {station: rack_front, slot: $slot, stand_off: [0.5, -0.25, 180.0], reach_top_m: 1.20}
  look:
    type: wait_for_templates
    params: {objects: [restraint, ctb], timeout_s: 20.0}
  approach:
    type: move_near_object
    params: {station: rack_front, object: ctb, stand_off: [0.825, -0.25, 180.0], max_move_m: 0.5,
             reach_top_m: 1.23}
  press_buckle:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: press, object: restraint, waypoint_set: press_button}
      execute_type: execute_step
      execute_params: {step: press}
  verify_release:
    type: verify_moved
    params: {object: restraint, step: press, min_move_m: 0.05, vanish_ok: true}
  grasp_handle:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: grasp, object: ctb, waypoint_set: front_handle_right, last: 1}
      execute_type: execute_step
      execute_params: {step: grasp}
  verify_grasp:
    type: verify_touch
    params: {side: right, pads: [index, middle, ring, little, palm], min_n: 1.0, min_pads: 2}
  pull_bag:
    type: pull_near_object
    params: {station: pull_out, object: ctb, reference_step: grasp, stand_off: [1.125, -0.25, 180.0], reach_top_m: 1.23, template: ctb,
             waypoint_set: front_handle_right}
  verify_bag_moved:
    type: verify_moved
    params: {object: ctb, step: grasp, min_move_m: 0.2, axis: [1.0, 0.0, 0.0], axis_frame: object}
  lift_bag:
    type: supervised_step
    params:
      plan_type: plan_hand_line
      plan_params: {step: lift, side: right, offset: [0.0, 0.0, 0.15], holding: ctb, force_max: 150.0,
                    tolerance_m: 0.08, tolerance_deg: 15.0}
      execute_type: execute_step
      execute_params: {step: lift}
  finish_lift:
    type: make_up_lift
    params: {step: lift, sides: [right]}
  carry_clear:
    type: move_near_object
    params: {station: carry_clear, object: ctb, reference_step: grasp, stand_off: [1.625, -0.25, 180.0], reach_top_m: 1.23, speed: 0.4,
             square_to: $slot, turn_about: [0.17, 0.0], keep_height: true}
