doc: >
  The paper's non-linear flow: X calls Y, Y returns to X, X then calls Z and W (in parallel);
  the block succeeds when both have ended. Y, Z and W are parameters (any element with a done outcome).
outcomes: [succeeded, failed]
params:
  y_type: {type: str, default: relay}
  z_type: {type: str, default: relay}
  w_type: {type: str, default: relay}
children:
  x: caller
  y: $y_type
  z: $z_type
  w: $w_type
  both: {type: join, params: {count: 2}}
subscriptions:
  - self.start -> both.start
  - self.start -> x.start
  - x.call -> y.start
  - y.done -> x.returned
  - y.failed -> x.returned
  - x.done -> z.start
  - x.done -> w.start
  - x.failed -> self.failed
  - z.done -> both.arrive
  - w.done -> both.arrive
  - both.done -> self.succeeded
