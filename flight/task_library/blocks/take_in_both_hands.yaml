doc: >
  A bag over one arm's payload (R2's ~9 kg; the paper's bags weigh up to 15 kg) taken out of its
  bay in both hands, as remove-ctb leaves it after weighing it: in its bay, the strap released, the
  right hand let go and free over it. The left wrist is tared, the right hand closed on nothing
  and the carriage backed out; a bag heavier than two hooks hold of a bag that tall (by the
  heft's weight) stays there. Else the robot stands square in front of the bag as it sees it, both
  hands hook the front handle side by side (planned on one sighting, the left checked against
  the right arm where its plan ends, reached open, closed together at half effort, each checked
  to hold), the carriage draws the bag out onto the ledge, the slide lifts both hands until it
  hangs (each wrist within one arm's payload) and the carriage carries it clear, squared to its
  slot; both hands are checked to carry it.
outcomes: [succeeded, failed]
params:
  slot: {type: str, default: lower-middle, doc: "the slot the bag came from (the carry squares to it)"}
children:
  tare_left: {type: tare_wrist, params: {side: left}}
  # the hand closes on nothing (open, its ring and little fingers hang below the bar's top) and
  # the carriage backs 0.2 m out, its height kept, the arm held, along the bag's outward axis as
  # the grasp saw it (the hand over a half CTB hides its markers): the hand leaves the bay over
  # the bag before the robot takes its next standing place (at another height)
  fist: {type: close_hands, params: {sides: [right], effort: 0.3}}
  back_out:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, reference_step: grasp, stand_off: [0.2, 0.0, 0.0],
                       from_base: true, keep_height: true, reach_top_m: 1.23}
  # what two hooks on the front handle hold depends on how the bag hangs from it (bag_size.py),
  # against the heft's weight (heavier by a few percent): single CTBs of up to 11.7 kg (115 N)
  # were held in every run, a 12.4 kg one lost a hand on the carry in one of two, a 15 kg one
  # fell; a half CTB hangs more steeply: up to 10.0 kg (98 N) held, 10.7 kg (105 N) slid out and
  # fell. A heavier bag stays in its bay, never pulled (pulled out past its centre of mass and
  # let down onto its ledge again, a 12.5 kg one slid off the ledge into the hooks)
  bag_height: {type: check_bag_height, params: {slot: $slot}}
  fits_tall: {type: check_bag_weight, params: {max_n: 115.0}}
  fits_short: {type: check_bag_weight, params: {max_n: 95.0}}
  too_heavy:
    type: relay
    params: {outcome: failed, reason: over_payload,
             detail: "the bag weighs more than two hooks on its front handle may hold of a bag that tall; it is left
               in its bay, the hand free"}
  approach_pair:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, stand_off: [0.825, 0.0, 180.0], max_move_m: 0.6,
                       reach_top_m: 1.23}
  # both grasps are planned on one sighting of the bag (the first hand's arm then hides its
  # markers), the left one's path checked against the right arm where its plan ends; both hands
  # reach the bar open and close together (ctb.yaml: each hook drags the bag towards its palm)
  plan_pair:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: grasp_pair, object: ctb, waypoint_set: pair_front_handle_right, last: 1, fresh_s: 1.5}
  plan_pair_left:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: grasp_pair_left, object: ctb, waypoint_set: pair_front_handle_left, last: 1,
                    beside: grasp_pair}
  reach_pair:
    type: supervised_step
    params:
      execute_type: execute_step
      execute_params: {step: grasp_pair}
  reach_pair_left:
    type: supervised_step
    params:
      execute_type: execute_step
      execute_params: {step: grasp_pair_left}
  hook_pair: {type: close_hands, params: {sides: [right, left], effort: 0.5}}
  held_pair:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: right, fingers: [index, middle], min_fingers: 2}
      max_check_retries: 0
  held_pair_left:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: left, fingers: [index, middle], min_fingers: 2}
      max_check_retries: 0
  # the carriage backs off with both hands closed on the bar, the arms held, as pull_bag does;
  # the arms hide the bag's markers from the head now: the check is that both hands still hold
  # it (a hand that came away strains on nothing; the lift after it weighs what they hold)
  pull_pair:
    type: supervised_step
    params:
      execute_type: pull_near_object
      execute_params: {station: pull_out, object: ctb, reference_step: grasp_pair, stand_off: [1.125, 0.0, 180.0],
                       reach_top_m: 1.23, template: ctb, waypoint_set: front_handle_right}
      check_type: verify_held
      check_params: {side: right, fingers: [index, middle], min_fingers: 2}
  held_pair_pulled:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: left, fingers: [index, middle], min_fingers: 2}
      max_check_retries: 0
  # the slide lifts both hands, the arms held, until the bag hangs from the bar (its back off
  # the ledge), each wrist within one arm's payload; the carry then keeps that height
  lift_pair:
    type: supervised_step
    params:
      execute_type: make_up_lift
      # two hooks of two fingers each held bags of up to 11.7 kg (115 N, 53-62 N a wrist) in every
      # run; a 12.4 kg one (122 N) lost a hand on the carry in one of two, and a 15 kg one (147 N)
      # fell from both: a heavier bag is not hung on them, and rests on its ledge again
      execute_params: {sides: [right, left], rise_m: 0.15, max_rise_m: 0.35, total_n: 115.0}
      max_execute_retries: 0
  carry_pair:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: carry_clear, object: ctb, reference_step: grasp_pair, stand_off: [1.625, 0.0, 180.0],
                       reach_top_m: 1.23, speed: 0.4, square_to: $slot, turn_about: [0.17, 0.0],
                       keep_height: true}
      check_type: verify_held
      check_params: {side: right, fingers: [index, middle], min_weight_n: 8.0}
      max_check_retries: 0
  held_pair_carried:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: left, fingers: [index, middle], min_weight_n: 8.0}
      max_check_retries: 0
subscriptions:
  - self.start -> tare_left.start
  - tare_left.done -> fist.start
  - fist.done -> back_out.start
  - back_out.succeeded -> bag_height.start
  - bag_height.tall -> fits_tall.start
  - bag_height.short -> fits_short.start
  - fits_tall.within -> approach_pair.start
  - fits_short.within -> approach_pair.start
  - fits_tall.over -> too_heavy.start
  - fits_short.over -> too_heavy.start
  - approach_pair.succeeded -> plan_pair.start
  - plan_pair.succeeded -> plan_pair_left.start
  - plan_pair_left.succeeded -> reach_pair.start
  - reach_pair.succeeded -> reach_pair_left.start
  - reach_pair_left.succeeded -> hook_pair.start
  - hook_pair.done -> held_pair.start
  - held_pair.succeeded -> held_pair_left.start
  - held_pair_left.succeeded -> pull_pair.start
  - pull_pair.succeeded -> held_pair_pulled.start
  - held_pair_pulled.succeeded -> lift_pair.start
  - lift_pair.succeeded -> carry_pair.start
  - carry_pair.succeeded -> held_pair_carried.start
  - held_pair_carried.succeeded -> self.succeeded
  - tare_left.failed -> self.failed
  - fist.failed -> self.failed
  - back_out.failed -> self.failed
  - bag_height.failed -> self.failed
  - fits_tall.failed -> self.failed
  - fits_short.failed -> self.failed
  - too_heavy.failed -> self.failed
  - approach_pair.failed -> self.failed
  - plan_pair.failed -> self.failed
  - plan_pair_left.failed -> self.failed
  - reach_pair.failed -> self.failed
  - reach_pair_left.failed -> self.failed
  - hook_pair.failed -> self.failed
  - held_pair.failed -> self.failed
  - held_pair_left.failed -> self.failed
  - pull_pair.failed -> self.failed
  - held_pair_pulled.failed -> self.failed
  - lift_pair.failed -> self.failed
  - carry_pair.failed -> self.failed
  - held_pair_carried.failed -> self.failed
