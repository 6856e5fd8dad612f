doc: >
  "Inspect the rack", from one operator command: stand in front of each slot in turn (the map's,
  as remove-ctb first does, the head tilted up for the upper shelf), look, and record what is
  there: the bag perception placed a template for inside the slot's bay, with its estimated pose
  (odom) and how sure (filtered poses seen, the filter's window, their spread), or no bag seen.
  The final report carries the table. Every station move is watched; seeing nothing is an answer.
outcomes: [succeeded, failed]
params:
  # how long the robot looks into each slot once its view settled
  observe_s: {type: float, default: 3.0, range: [0.5, 60.0]}
children:
  stand_lower_left:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: lower-left, stand_off: [0.5, -0.25, 180.0]}
  look_lower_left: {type: inspect_slot, params: {slot: lower-left, observe_s: $observe_s}}
  stand_lower_middle:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: lower-middle, stand_off: [0.5, -0.25, 180.0]}
  look_lower_middle: {type: inspect_slot, params: {slot: lower-middle, observe_s: $observe_s}}
  stand_lower_right:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: lower-right, stand_off: [0.5, -0.25, 180.0]}
  look_lower_right: {type: inspect_slot, params: {slot: lower-right, observe_s: $observe_s}}
  stand_upper_right:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_look_upper, slot: upper-right, stand_off: [0.5, -0.25, 180.0]}
  look_upper_right: {type: inspect_slot, params: {slot: upper-right, observe_s: $observe_s}}
  stand_upper_middle:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_look_upper, slot: upper-middle, stand_off: [0.5, -0.25, 180.0]}
  look_upper_middle: {type: inspect_slot, params: {slot: upper-middle, observe_s: $observe_s}}
  stand_upper_left:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_look_upper, slot: upper-left, stand_off: [0.5, -0.25, 180.0]}
  look_upper_left: {type: inspect_slot, params: {slot: upper-left, observe_s: $observe_s}}
subscriptions:
  - self.start -> stand_lower_left.start
  - stand_lower_left.succeeded -> look_lower_left.start
  - look_lower_left.done -> stand_lower_middle.start
  - stand_lower_middle.succeeded -> look_lower_middle.start
  - look_lower_middle.done -> stand_lower_right.start
  - stand_lower_right.succeeded -> look_lower_right.start
  - look_lower_right.done -> stand_upper_right.start
  - stand_upper_right.succeeded -> look_upper_right.start
  - look_upper_right.done -> stand_upper_middle.start
  - stand_upper_middle.succeeded -> look_upper_middle.start
  - look_upper_middle.done -> stand_upper_left.start
  - stand_upper_left.succeeded -> look_upper_left.start
  - look_upper_left.done -> self.succeeded
  - stand_lower_left.failed -> self.failed
  - look_lower_left.failed -> self.failed
  - stand_lower_middle.failed -> self.failed
  - look_lower_middle.failed -> self.failed
  - stand_lower_right.failed -> self.failed
  - look_lower_right.failed -> self.failed
  - stand_upper_right.failed -> self.failed
  - look_upper_right.failed -> self.failed
  - stand_upper_middle.failed -> self.failed
  - look_upper_middle.failed -> self.failed
  - stand_upper_left.failed -> self.failed
  - look_upper_left.failed -> self.failed
