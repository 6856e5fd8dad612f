doc: >
  "Transfer the CTB from one slot to another", from one operator command: remove-ctb from slot
  `from` (its every step, check and recovery: the strap released, the bag hooked, pulled, lifted
  and carried clear); travel with it to slot `to`, of the same rack or of another a few metres
  away (the base's route planned collision-free against the map with the bag carried along,
  within the carriage's limits, watched on the wrist force); locate `to`'s rack by its labels
  (from then on its slots stand where the labels put them, not where the map has them); check
  by looking that `to` holds no bag (a full bay fails with its reason and asks the operator);
  then stow-ctb into `to` (carried there, inserted, let go, checked seated and retained by
  looking). One final report for the whole.
outcomes: [succeeded, failed]
params:
  from: {type: str, default: lower-middle}
  to: {type: str, default: rack2-lower-middle}
  # how long the robot may search the buckle's button by touch before it asks for help
  search_budget_s: {type: float, default: 150.0, range: [10.0, 600.0]}
children:
  # the stow holds the bag in one hand: a bag over one arm's payload is left in its bay
  unstow: {type: remove_ctb, params: {slot: $from, search_budget_s: $search_budget_s, two_hands: failed}}
  travel:
    type: supervised_step
    params:
      # 1.0 m out of to's bay, 0.25 m to its left, facing it: the labels over the held bag's
      # top in the head cameras' view; at 0.4 of the carriage's speed, as a bag is carried
      execute_type: travel_to_slot
      execute_params: {station: carry_look_labels, slot: $to, stand_off: [1.0, -0.25, 180.0], speed: 0.4,
                       max_move_m: 4.0, holding: ctb, template: ctb, waypoint_set: stow_front_handle_right,
                       waypoint: carry}
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
  locate_rack: {type: locate_rack, params: {slot: $to}}
  check_free:
    type: supervised_step
    params:
      execute_type: verify_slot_free
      execute_params: {slot: $to, ignore: [ctb]}
  stow: {type: stow_ctb, params: {slot: $to}}
subscriptions:
  - self.start -> unstow.start
  - unstow.succeeded -> travel.start
  - travel.succeeded -> locate_rack.start
  - locate_rack.done -> check_free.start
  - check_free.succeeded -> stow.start
  - stow.succeeded -> self.succeeded
  - unstow.failed -> self.failed
  - travel.failed -> self.failed
  - locate_rack.failed -> self.failed
  - check_free.failed -> self.failed
  - stow.failed -> self.failed
