doc: >
  "Remove the CTB from the rack" (the paper's experiment), from one operator command: move in
  front of the rack, wait for perception to place the restraint's and the bag's templates, stand
  where the bag's template says (every standing place after the first look is relative to it), then
  the Affordance Task: press the buckle's button and check by looking that the strap let go,
  tare the wrist, hook the bag's front handle and check the grasp by its fingers, pull the bag out and
  check by looking that it moved and by the fingers that the hand still holds it, carry it clear
  and check that the wrist carries its weight. Every step is watched (Plan, Execute and Verify
  watchers); the press presses harder, then searches by touch, before it asks for help.
outcomes: [succeeded, failed]
params:
  side: {type: str, default: right}
  slot: {type: str, default: lower-middle}
  # how long the robot may search the buckle's button by touch before it asks for help
  search_budget_s: {type: float, default: 150.0, range: [10.0, 600.0]}
  two_hands: {type: str, default: done, choices: [done, failed], doc: "a bag over one arm's payload: done, it
    is carried out in both hands if it weighs what two hooks hold of a bag that tall (a single CTB up to
    115 N, a half one up to 95 N; a heavier one stays in its bay and the Block fails over_payload); failed,
    it is left in its bay, the hand free, and the Block fails over_payload"}
children:
  # station moves are watched too: a motion the controller dropped is tried again from where
  # the robot stopped (twice), then the operator is asked
  move_to_rack:
    type: supervised_step
    params:
      # in front of the slot the command names (the map's), looking into it: for a slot of the
      # upper shelf (0.83 m above the lower one) the carriage lifts the robot 0.63 m, the head
      # under the line from the rack's top past a single CTB's markers (lifted as far as the
      # shelf, 0.83 m, the rack's top hides them)
      execute_type: move_near_object
      execute_params: {station: rack_front, slot: $slot, stand_off: [0.5, -0.25, 180.0], reach_top_m: 1.20}
  look: {type: wait_for_templates, params: {objects: [restraint, ctb], timeout_s: 20.0}}
  # where the robot works is a relation to the bag it sees, not a point of the map: the base
  # stands 0.825 m out from the bag's centre, 0.25 m to the bag's left, facing it; the arms work a
  # bag's template up to 1.23 m over the floor (a single CTB on the lower shelf is at 1.21 m, a
  # half one at 1.03 m: the carriage stays down), a higher one lifts the carriage by the excess
  approach:
    type: supervised_step
    params:
      execute_type: move_near_object
      # a bag seen more than 0.5 m from where the slot put the robot is not the bag of that slot
      execute_params: {station: rack_front, object: ctb, stand_off: [0.825, -0.25, 180.0], max_move_m: 0.5,
                       reach_top_m: 1.23}
  press_buckle:
    type: recovering_step
    params:
      plan_type: plan_step
      # a button a few cm over the shelf (a half CTB's strap, or a low marker's estimate of it)
      # leaves no room for the straight push under the hand: then it is pushed from above
      plan_params: {step: press, object: restraint, waypoint_set: press_button, alternates: [press_button_from_above]}
      execute_type: execute_step
      execute_params: {step: press}
      check_type: verify_moved
      check_params: &strap_moved {object: restraint, step: press, min_move_m: 0.05, vanish_ok: true}
      # a press that failed (stopped for its force, or felt nothing) may have let the strap go:
      # look before pressing again
      look_type: verify_moved
      look_params: *strap_moved
      # the search first presses the button harder (a stiff buckle: the soft press's ~35 N at the
      # wrist moves a 23 N button short of its release), aimed 4, 8, 12 mm deeper: 46-60 N at the
      # wrist, within the template's 60 N; a press stopped for its force ends the escalation, and
      # the rings around the estimate press as deep as the deepest that was not
      recover_type: tactile_search
      recover_params: {step: press, waypoint_set: probe_button, alternates: [probe_button_from_above], rings: 3,
                       max_probes: 27, time_budget_s: $search_budget_s, deeper_m: [0.004, 0.008, 0.012]}
  # the wrist read with the hand free and still (after the press): what the held checks measure
  # the bag's weight from; without it they use the sensor's model tare of the hand
  tare_wrist: {type: tare_wrist, params: {side: right}}
  # the hook from above needs the room over the bag's front handle: its hand (the fingers over the
  # bar to 5 cm behind it, the wrist 11 cm in front of it, the approach from 8 cm above) must be
  # clear of the rack. A single CTB deep in an upper bay has the rack's top 8 mm over its handle:
  # the robot first draws it out from below (judged on the bag it sees against the map's boxes)
  headroom:
    type: check_headroom
    params: {object: ctb, region: &hand_room [[0.10, -0.06, 0.245], [0.36, 0.06, 0.40]], margin_m: 0.01}
  # drawing the bag out from below, the carriage as low as where the robot looks into an upper bay
  # (0.63 m up: over a single CTB, 0.81 m, the rack's top hides its markers, and the hook from
  # below plans there as well): stand by the bag as the press saw it, the index hooks up behind
  # the bar (palm up), the carriage backs off 0.27 m along the bag's outward axis with the arm
  # held (a bag pulled by its top tips forward until its back corner meets the rack's top: it
  # comes as far as it slides), the hand lets go and drops out of the gap behind the bar, and the robot stands
  # back to see how far the bag came
  approach_under:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, reference_step: press, stand_off: [0.825, -0.25, 180.0],
                       max_move_m: 0.5, reach_top_m: 1.41}
  hook_under:
    type: supervised_step
    params:
      plan_type: plan_step
      plan_params: {step: hook_under, object: ctb, waypoint_set: under_front_handle_right, last: 1}
      execute_type: execute_step
      execute_params: {step: hook_under}
  # the stroke stops when the robot sees room: the carriage backs off along the bag's outward
  # axis (as the hook saw it), the arm held, and every pose perception gives of the bag meanwhile
  # is judged as the bag will rest when let go (pulled by its top it tips forward onto its front
  # bottom edge), moved on by what the hand has moved since (the filtered pose runs ~0.5 s
  # behind): it stops once the hook from above has room there with 1 cm more than the check
  # after it (stepping back in to right the bag pushes it back), at the longest stroke, 0.40 m
  # (the hook takes up ~5 cm and the bag lags the hand as it tips), or when the bag is not seen
  # for 2 s. A pull stopped for its force (the bag wedged) ends the stroke as a finished one
  # does: the look after it tells how far the bag came
  draw_under:
    type: draw_until_room
    params: {station: pull_out, object: ctb, reference_step: hook_under, stand_off: [1.225, -0.25, 180.0],
             reach_top_m: 1.41, template: ctb, waypoint_set: under_front_handle_right,
             region: *hand_room, margin_m: 0.01, extra_margin_m: 0.01, rest_about: [0.125, 0.0, -0.21], lag_s: 0.5}
  # the bag tipped forward onto its front edge (its top ~8 cm out) stays wedged under the rack's
  # top, leaning on the index behind its bar (let go so, the hand drags it further over as it
  # drops): the carriage steps 8 cm back in from where the draw stopped, the closed index pushing
  # the face upright (a bag that slid out flat is pushed back ~6 cm), before the hand opens and
  # drops clear
  right_under:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: pull_out, object: ctb, reference_step: hook_under, stand_off: [-0.08, 0.0, 0.0],
                       from_base: true, reach_top_m: 1.41, speed: 0.3}
  let_go_under: {type: open_hand, params: {side: right, preset: point}}
  # the bag leans back on the index behind its bar and the index's tip is pressed up against the
  # rack's top: the carriage backs the straight index out along itself, the way it came in
  # (6 cm along -f: 3.4 cm out, 4.9 cm down), the arm held, the wrist force watched (drawn
  # straight down, the inclined index would jam between the bar and the face)
  release_under:
    type: supervised_step
    params:
      execute_type: pull_near_object
      execute_params: {station: pull_out, object: ctb, reference_step: hook_under, stand_off: [0.034, 0.0, 0.0],
                       from_base: true, reach_top_m: 1.459, speed: 0.3, template: ctb,
                       waypoint_set: under_front_handle_right}
  # 5 cm farther back than where the draw stopped, to see the bag
  look_under:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, reference_step: hook_under, stand_off: [0.096, 0.0, 0.0],
                       from_base: true, reach_top_m: 1.41}
  headroom_again:
    type: check_headroom
    params: {object: ctb, region: *hand_room, margin_m: 0.01, fresh_s: 1.5, max_no_room: 0}
  # by the bag as seen now (drawn out, its face out of the bay and seen from any height), where
  # the hook from above works it
  approach_again:
    type: supervised_step
    params:
      execute_type: move_near_object
      execute_params: {station: rack_front, object: ctb, stand_off: [0.825, -0.25, 180.0], max_move_m: 0.5,
                       reach_top_m: 1.23}
  grasp_handle:
    type: supervised_step
    params:
      plan_type: plan_step
      # a grasp that failed may have dragged the bag (fingers closing on its top, a half CTB's
      # lower handle missed): the next plan waits for the bag seen where it is now
      plan_params: {step: grasp, object: ctb, waypoint_set: front_handle_right, last: 1, fresh_s: 1.5}
      execute_type: execute_step
      execute_params: {step: grasp}
      # the hooking fingers strain on the bar (its weight on the proximal links, a hook can
      # touch no pad at all); the index and the middle carry the bag (in a hook over the middle
      # of the bar they strain 2.5-5 N m, the ring and little under 0.5): a hook of the ring and
      # little alone (the hand closed off the end of the bar) lets the bag go on the carry, so it
      # is grasped again, never pulled
      check_type: verify_held
      check_params: {side: right, fingers: [index, middle], min_fingers: 2}
      # the hand that did not grip still rests on the handle: it opens and backs off along its
      # approach before the grasp is planned again
      undo_type: back_off_step
      undo_params: {step: grasp}
  # the bag weighed before it is pulled (weighing.py): the slide rises by centimetres, the arm
  # held, until a rise adds no weight (the front off the shelf, the bag on its back edge: it is
  # weighed by the moments about that edge, where the bag is seen), and goes back down. A bag
  # heavier than one arm is rated to carry (R2's ~9 kg) is let go as it lay and, if tall, taken
  # in both hands (below)
  heft: {type: heft_bag, params: {side: right, slot: $slot}}
  pull_bag:
    type: supervised_step
    params:
      # the arm alone draws the bag ~3 cm: the carriage backs off along the bag's outward axis
      # (as the grasp saw the bag) with the hand closed and the arm held, watched on the wrist
      # force against the template's pull wrench, and the check looks that the bag came out
      # along that axis (reference: the grasp's estimate)
      execute_type: pull_near_object
      execute_params: {station: pull_out, object: ctb, reference_step: grasp, stand_off: [1.125, -0.25, 180.0],
                       reach_top_m: 1.23, template: ctb, waypoint_set: front_handle_right}
      check_type: verify_moved
      check_params: {object: ctb, step: grasp, min_move_m: 0.2, axis: [1.0, 0.0, 0.0], axis_frame: object}
  # the bag rests on the ledge: the fingers must still be closed on its handle (a hand that
  # came away closes on nothing); asked at once, as a redo cannot grasp again
  hold_after_pull:
    type: supervised_step
    params:
      check_type: verify_held
      check_params: {side: right}
      max_check_retries: 0
  # the bag's back still rests on the ledge: the arm lifts its front first, so the bag turns to
  # how it hangs in the hook while its back is still supported. Carried off the ledge level, a
  # heavy bag swings down ~50 deg as its back leaves the edge and prises the hook open. The arm
  # sags and tilts under the load (its controller compensates its own weight, not the bag's): a
  # lift that ends 8 cm short and 15 deg turned has done its work (lifted again, the hanging bag
  # would only be shaken), and the check is the grip
  lift_bag:
    type: supervised_step
    params:
      plan_type: plan_hand_line
      plan_params: {step: lift, side: right, offset: [0.0, 0.0, 0.15], holding: ctb, force_max: 150.0,
                    tolerance_m: 0.08, tolerance_deg: 15.0}
      execute_type: execute_step
      execute_params: {step: lift}
      check_type: verify_held
      check_params: {side: right}
      max_check_retries: 0
  # where the loaded arm sagged short of the lift's end (a heavy bag), the carriage's slide
  # lifts the robot by what is missing, read again from the encoders as more of the bag's
  # weight comes onto the hand, so the bag hangs in the hook before its back leaves the ledge;
  # the carry then keeps that height. A bag heavier than one arm is rated to carry (R2's ~9 kg)
  # shows it on the wrist before it hangs: the slide goes back down, the bag's back on its
  # ledge, and the operator is asked at once (a retry would only lift it again)
  finish_lift:
    type: supervised_step
    params:
      execute_type: make_up_lift
      execute_params: {step: lift, sides: [right]}
      max_execute_retries: 0
  carry_clear:
    type: supervised_step
    params:
      execute_type: move_near_object
      # at 0.4 of the carriage's speed: the bag's back leaves the ledge and it swings in the
      # hook; at full speed a 14 kg bag swung out of it when the carriage stopped
      # turned on the way about the hooked bar to face the way its slot does: a bag turned in its
      # bay would leave the ledge one back corner first, roll off it and twist out of the hook
      execute_params: {station: carry_clear, object: ctb, reference_step: grasp, stand_off: [1.625, -0.25, 180.0],
                       reach_top_m: 1.23, speed: 0.4, square_to: $slot, turn_about: [0.17, 0.0],
                       keep_height: true}
      # off the ledge the bag hangs in the hook: the wrist carries its weight (1.8-15 kg bags:
      # 18-147 N; 8 N or more over the tare) and the fingers stay closed on the handle. A
      # dropped bag also moved, so only this tells it: asked at once, never a success
      check_type: verify_held
      check_params: {side: right, min_weight_n: 8.0}
      max_check_retries: 0
  # ---- a bag over one arm's payload, in both hands (the paper's bags weigh up to 15 kg, R2's
  # arms carry ~9 each). The heft set the bag down as it lay in its bay. The hook cannot open
  # there: it drew the bar up to the palm, the face behind its fingers. The fingers' outer links
  # straighten (UNHOOK), the fingers pointing down into the gap, and the hand rises out of it;
  # then it opens; the left wrist is read free; the robot stands square in front of the bag as
  # it sees it now
  unhook: {type: open_hand, params: {side: right, preset: unhook}}
  lift_off:
    type: supervised_step
    params:
      plan_type: plan_hand_line
      plan_params: {step: lift_off, side: right, offset: [0.0, 0.0, 0.08], holding: ctb, hand: unhook,
                    force_max: 40.0, tolerance_m: 0.03, tolerance_deg: 6.0}
      execute_type: execute_step
      execute_params: {step: lift_off}
  let_go_front: {type: open_hand, params: {side: right}}
  released_front:
    type: supervised_step
    params:
      check_type: verify_released
      check_params: {side: right}
      max_check_retries: 0
  in_both_hands:
    type: relay
    params: {outcome: $two_hands, reason: over_payload,
             detail: "the bag weighs more than one arm may carry; it is left in its bay, the hand free"}
  both_hands: {type: take_in_both_hands, params: {slot: $slot}}
subscriptions:
  - self.start -> move_to_rack.start
  - move_to_rack.succeeded -> look.start
  - look.done -> approach.start
  - approach.succeeded -> press_buckle.start
  - press_buckle.succeeded -> tare_wrist.start
  - tare_wrist.done -> headroom.start
  - tare_wrist.failed -> headroom.start
  - headroom.room -> grasp_handle.start
  - headroom.no_room -> approach_under.start
  - approach_under.succeeded -> hook_under.start
  - hook_under.succeeded -> draw_under.start
  - draw_under.done -> right_under.start
  - draw_under.failed -> right_under.start
  - right_under.succeeded -> let_go_under.start
  - let_go_under.done -> release_under.start
  - release_under.succeeded -> look_under.start
  - look_under.succeeded -> headroom_again.start
  - headroom_again.room -> approach_again.start
  - approach_again.succeeded -> grasp_handle.start
  - grasp_handle.succeeded -> heft.start
  - heft.light -> pull_bag.start
  - heft.heavy -> unhook.start
  - unhook.done -> lift_off.start
  - lift_off.succeeded -> let_go_front.start
  - pull_bag.succeeded -> hold_after_pull.start
  - hold_after_pull.succeeded -> lift_bag.start
  - lift_bag.succeeded -> finish_lift.start
  - finish_lift.succeeded -> carry_clear.start
  - let_go_front.done -> released_front.start
  - released_front.succeeded -> in_both_hands.start
  - in_both_hands.done -> both_hands.start
  - carry_clear.succeeded -> self.succeeded
  - move_to_rack.failed -> self.failed
  - look.failed -> self.failed
  - approach.failed -> self.failed
  - press_buckle.failed -> self.failed
  - headroom.failed -> self.failed
  - hook_under.failed -> self.failed
  - right_under.failed -> self.failed
  - let_go_under.failed -> self.failed
  - release_under.failed -> self.failed
  - look_under.failed -> self.failed
  - headroom_again.failed -> self.failed
  - approach_under.failed -> self.failed
  - approach_again.failed -> self.failed
  - grasp_handle.failed -> self.failed
  - pull_bag.failed -> self.failed
  - hold_after_pull.failed -> self.failed
  - heft.failed -> self.failed
  - lift_bag.failed -> self.failed
  - finish_lift.failed -> self.failed
  - carry_clear.failed -> self.failed
  - unhook.failed -> self.failed
  - let_go_front.failed -> self.failed
  - released_front.failed -> self.failed
  - in_both_hands.failed -> self.failed
  - lift_off.failed -> self.failed
  - both_hands.succeeded -> self.succeeded
  - both_hands.failed -> self.failed
