doc: >
  "Remove the CTB from the rack" (the paper's experiment), from one operator command: move in
  front of the rack, wait for perception to place the restraint's and the bag's templates, then
  the Affordance Task: press the buckle's button and check by looking that the strap let go,
  hook the bag's front handle and check the grasp by touch, pull the bag out and check by
  looking that it moved, carry it clear. Every step is watched (Plan, Execute and Verify
  watchers); the press has a tactile search before it asks for help.
outcomes: [succeeded, failed]
params:
  side: {type: str, default: right}
children:
  # station moves are watched too: a motion the controller dropped is tried again from where
  # the robot stopped (twice), then the operator is asked
  move_to_rack:
    type: supervised_step
    params: {execute_type: move_to_station, execute_params: {station: rack_front}}
  look: {type: wait_for_templates, params: {objects: [restraint, ctb], timeout_s: 20.0}}
  press_buckle:
    type: recovering_step
    params:
      plan_type: plan_step
      plan_params: {step: press, object: restraint, waypoint_set: press_button}
      execute_type: execute_step
      execute_params: {step: press}
      check_type: verify_moved
      check_params: {object: restraint, step: press, min_move_m: 0.05, vanish_ok: true}
      recover_type: tactile_search
      recover_params: {step: press, waypoint_set: probe_button, rings: 3, max_probes: 24, time_budget_s: 150}
  grasp_handle:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: grasp, object: ctb, waypoint_set: front_handle_right, last: 1}
      execute_type: execute_step
      execute_params: {step: grasp}
      check_type: verify_touch
      check_params: {side: right, pads: [index, middle, ring, little, palm], min_n: 1.0, min_pads: 2}
  pull_bag:
    type: supervised_step
    params:
      # the arm alone draws the bag ~3 cm: the carriage backs off with the hand closed and the arm
      # held, watched on the wrist force against the template's pull wrench, and the check looks
      # that the bag came out (reference: the grasp's estimate)
      execute_type: pull_to_station
      execute_params: {station: pull_out, template: ctb, waypoint_set: front_handle_right}
      check_type: verify_moved
      check_params: {object: ctb, step: grasp, min_move_m: 0.3, axis: [-1.0, 0.0, 0.0]}
  carry_clear:
    type: supervised_step
    params: {execute_type: move_to_station, execute_params: {station: carry_clear}}
subscriptions:
  - self.start -> move_to_rack.start
  - move_to_rack.succeeded -> look.start
  - look.done -> press_buckle.start
  - press_buckle.succeeded -> grasp_handle.start
  - grasp_handle.succeeded -> pull_bag.start
  - pull_bag.succeeded -> carry_clear.start
  - carry_clear.succeeded -> self.succeeded
  - move_to_rack.failed -> self.failed
  - look.failed -> self.failed
  - press_buckle.failed -> self.failed
  - grasp_handle.failed -> self.failed
  - pull_bag.failed -> self.failed
  - carry_clear.failed -> self.failed
