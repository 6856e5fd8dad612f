doc: >
  "Stow the CTB in a slot", from one operator command, the bag held in the right hand's hook on
  its front handle (as remove-ctb leaves it): carry it in front of the slot (the base placed so
  the hand lands at a place of the slot's frame, from the map), raise it so its lowest corner
  clears the shelf's edge, carry it into the bay, lower it onto the shelf (its back corner lands
  first and slides in as it lies down), let go (the hand opens and retreats up), check that the hand let go, stand back and step up to the slot;
  a bag seen lying flat but too far out is pushed along the bay by its face; then check by
  looking that the bag is seated and retained: its markers' pose inside the bay within the
  tolerances, flat on the shelf, not drifting. Every step is watched; each carriage move with
  the bag is bounded on the wrist force.
outcomes: [succeeded, failed]
params:
  slot: {type: str, default: lower-right}
children:
  # the stow holds the bag in the right hand: one in both hands (remove-ctb's carry of a bag over
  # one arm's payload) is not stowed, the Block fails at once with the bag held
  one_hand: {type: verify_released, params: {side: left}}
  carry_to_slot:
    type: supervised_step
    params:
      # 0.45 m out of the bay's front: the hanging bag's far side (0.25 m past the hand) stays
      # clear of the shelf's ledge (0.15 m out); at 0.4 of the carriage's speed, as it was carried
      execute_type: carry_to_slot
      execute_params: {station: carry_clear, slot: $slot, hand_at: [0.45, 0.0], speed: 0.4, max_move_m: 2.5,
                       template: ctb, waypoint_set: stow_front_handle_right, waypoint: carry}
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
  # the bag hangs in the hook, its back-bottom corner lowest (~0.59 m under the palm): raised to
  # 0.7 m over the shelf, that corner passes over the shelf's edge. The carriage's slide lifts
  # the robot, the arm held: an arm raising a heavy bag sags under it (its controller
  # compensates its own weight, not the bag's: 5 cm at 12 kg) and its tracking watch stops it.
  # The line is planned only for its end; the slide rises until the encoders put the palm there
  raise_bag:
    type: supervised_step
    params:
      plan_type: plan_hand_over_slot
      plan_params: {step: raise, side: right, slot: $slot, height_m: 0.7, holding: ctb, force_max: 150.0,
                    tolerance_m: 0.04, tolerance_deg: 15.0}
      execute_type: make_up_lift
      execute_params: {step: raise, sides: [right], max_rise_m: 0.5, probe_m: 0.0}
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
  insert_bag:
    type: supervised_step
    params:
      # the hand 0.2 m into the bay, as deep as the carriage goes (its platform stops 0.35 m in
      # front of the base, at the rack's lower panel, less a margin for the rack's place): the
      # hanging bag (0.25 m either side of the hand) over the shelf and its ledge
      execute_type: carry_to_slot
      execute_params: {station: carry_clear, slot: $slot, hand_at: [-0.2, 0.0], speed: 0.3, max_move_m: 1.0,
                       template: ctb, waypoint_set: stow_front_handle_right, waypoint: carry}
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
  # lowered, the bag's back-bottom corner (under the hand as it hangs) lands on the shelf and the
  # bag turns ~15 deg towards lying on its bottom, the hand pressing it onto that corner; lower
  # still, the bag is a strut on its corner and jams. A single CTB's corner lands with the palm
  # 0.54 m over the shelf; a half CTB (its markers and handle where a single one's are) still
  # hangs there: the hand goes on down 2 cm at a time, to 0.34 m (a half CTB's corner lands near
  # 0.36), until the shelf takes a quarter of the weight the wrist carried with the bag hanging
  # (a heavy bag sags the arm: the line may end 8 cm short)
  lower_bag:
    type: supervised_step
    params:
      execute_type: lower_until_rest
      execute_params: {slot: $slot, side: right, holding: ctb, height_m: 0.54, floor_m: 0.34, step_m: 0.02,
                       share: 0.25, force_max: 150.0, tolerance_m: 0.08, tolerance_deg: 20.0}
      check_type: verify_held
      check_params: {side: right}
      max_check_retries: 0
  # the bag stands on its back corner, its centre of mass nearly over it (hanging, the corner is
  # under the handle): let go so, it may fall onto its back. The carriage draws the hand 14 cm
  # out of the bay, the arm held, tipping the bag about its corner towards its bottom (laid flat,
  # the handle is 0.30 m out from that corner), its centre of mass out over the corner: the hand
  # lags the carriage under a heavy bag (drawn 6 cm, an 8 kg bag still leaned back). Drawn
  # further, the bag is let go nearer the bay's front and lies too far out (drawn 20 cm, 2 of 17
  # stowed bags lay with their centre 0.12-0.14 m into the bay)
  tip_bag:
    type: supervised_step
    params:
      execute_type: carry_to_slot
      execute_params: {station: carry_clear, slot: $slot, hand_at: [-0.06, 0.0], speed: 0.2, max_move_m: 0.3,
                       template: ctb, waypoint_set: stow_front_handle_right, waypoint: carry}
  # the hand opens where it is: the bag tips forward onto its bottom about its back corner and
  # slides into the bay (the arm, folded so far in, has no room to lift the hand; the open
  # fingers lie over the bag's top). A heavy bag may fall onto the open fingers, half turned:
  # the open hand follows it down, 2 cm at a time, until the wrist is light; or the opened
  # fingers still reach down through the gap between the handle's bar and the bag's face and
  # the bag leans on them (the wrist pushed up, the fingers straining): the open hand rises,
  # 2 cm at a time, until they are out
  release_bag:
    type: supervised_step
    params:
      execute_type: let_go_onto_shelf
      execute_params: {side: right, holding: ctb, step_m: 0.02, max_drop_m: 0.08, max_lift_m: 0.08,
                       tolerance_m: 0.08}
      check_type: verify_released
      check_params: {side: right}
  # the carriage backs off, the arm held: the open hand slides out over the bag's top
  back_off:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: carry_clear, slot: $slot, stand_off: [1.0, -0.25, 180.0], speed: 0.3}
  stand_back:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: stow_back, slot: $slot, stand_off: [1.0, -0.25, 180.0]}
  look_at_slot:
    type: supervised_step
    params:
      # where remove-ctb first looks into a slot: the bag's markers in both cameras' views
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: $slot, stand_off: [0.5, -0.25, 180.0]}
  # a bag let go near the bay's front may lie flat but too far out (its centre 0.06-0.14 m into
  # the bay, the seated check needs 0.15; under 0.2 m, for the estimate's error): it is pushed
  # along the bay by its face. The robot stands by the bag as it sees it (where remove-ctb works
  # a bag), the index touches the face and the carriage pushes, the arm held, until the
  # fingertip is 0.16 m into the bay (the bag's centre ~0.29 m in, as bags stand in their bays),
  # bounded on the wrist; it draws the hand back out, stands back and looks again
  depth: {type: check_depth, params: {slot: $slot, object: ctb, depth_m: [0.2, 0.75]}}
  approach_push:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, stand_off: [0.825, -0.25, 180.0], max_move_m: 0.6,
                       reach_top_m: 1.23}
  touch_face:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: push, object: ctb, waypoint_set: push_face_right, alternates: [push_face_right_from_above],
                    last: 1, fresh_s: 1.5}
      execute_type: execute_step
      execute_params: {step: push}
  push_in:
    type: supervised_step
    params:
      execute_type: carry_to_slot
      execute_params: {station: carry_clear, slot: $slot, hand_at: [-0.02, 0.0], keep_sideways: true, keep_height: true,
                       speed: 0.2, max_move_m: 0.5, template: ctb, waypoint_set: push_face_right, waypoint: push}
  push_out:
    type: supervised_step
    params:
      execute_type: carry_to_slot
      execute_params: {station: carry_clear, slot: $slot, hand_at: [0.35, 0.0], keep_sideways: true, keep_height: true,
                       speed: 0.3, max_move_m: 0.6, template: ctb, waypoint_set: push_face_right, waypoint: push}
  stand_back_again:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: stow_back, slot: $slot, stand_off: [1.0, -0.25, 180.0]}
  # a bag the look did not see (a half CTB turned low in its bay: its face's markers at the
  # bottom edge of the head cameras' view, cut off) is looked at from 0.35 m farther back, where
  # the same markers stand higher in the view
  look_back:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: $slot, stand_off: [0.85, -0.25, 180.0]}
  look_again:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: $slot, stand_off: [0.5, -0.25, 180.0]}
  seated:
    type: supervised_step
    params:
      check_type: verify_seated
      check_params: {slot: $slot, object: ctb}
subscriptions:
  - self.start -> one_hand.start
  - one_hand.done -> carry_to_slot.start
  - one_hand.failed -> self.failed
  - carry_to_slot.succeeded -> raise_bag.start
  - raise_bag.succeeded -> insert_bag.start
  - insert_bag.succeeded -> lower_bag.start
  - lower_bag.succeeded -> tip_bag.start
  - tip_bag.succeeded -> release_bag.start
  - release_bag.succeeded -> back_off.start
  - back_off.succeeded -> stand_back.start
  - stand_back.succeeded -> look_at_slot.start
  - look_at_slot.succeeded -> depth.start
  - depth.deep -> seated.start
  - depth.shallow -> approach_push.start
  - depth.unseen -> look_back.start
  - look_back.succeeded -> seated.start
  - approach_push.succeeded -> touch_face.start
  - touch_face.succeeded -> push_in.start
  - push_in.succeeded -> push_out.start
  - push_out.succeeded -> stand_back_again.start
  - stand_back_again.succeeded -> look_again.start
  - look_again.succeeded -> seated.start
  - seated.succeeded -> self.succeeded
  - carry_to_slot.failed -> self.failed
  - raise_bag.failed -> self.failed
  - insert_bag.failed -> self.failed
  - lower_bag.failed -> self.failed
  - tip_bag.failed -> self.failed
  - release_bag.failed -> self.failed
  - back_off.failed -> self.failed
  - stand_back.failed -> self.failed
  - look_at_slot.failed -> self.failed
  - depth.failed -> self.failed
  - approach_push.failed -> self.failed
  - touch_face.failed -> self.failed
  - push_in.failed -> self.failed
  - push_out.failed -> self.failed
  - stand_back_again.failed -> self.failed
  - look_again.failed -> self.failed
  - look_back.failed -> self.failed
  - seated.failed -> self.failed
