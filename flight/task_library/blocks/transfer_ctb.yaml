doc: >
  "Transfer the CTB from one slot to another", from one operator command: remove-ctb from slot
  `from` (its every step, check and recovery: the strap released, the bag hooked, pulled, lifted
  and carried clear), then stow-ctb into slot `to` (carried there, inserted, let go, checked
  seated and retained by looking). One final report for the whole.
outcomes: [succeeded, failed]
params:
  from: {type: str, default: lower-middle}
  to: {type: str, default: lower-right}
  # how long the robot may search the buckle's button by touch before it asks for help
  search_budget_s: {type: float, default: 150.0, range: [10.0, 600.0]}
children:
  unstow: {type: remove_ctb, params: {slot: $from, search_budget_s: $search_budget_s}}
  stow: {type: stow_ctb, params: {slot: $to}}
subscriptions:
  - self.start -> unstow.start
  - unstow.succeeded -> stow.start
  - stow.succeeded -> self.succeeded
  - unstow.failed -> self.failed
  - stow.failed -> self.failed
