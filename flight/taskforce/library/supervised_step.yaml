doc: >
  One supervised step of an Affordance Task (the paper's Fig. 6): plan, execute, verify, each
  watched. A failed plan is replanned (5 failures: pause and ask); a failed execution is
  replanned and retried (twice, then ask); a failed check redoes the step once, then asks.
  Before a redo after a failed check, undo takes back what the step left (a hand on a handle it
  did not grip: no plan may start in contact); a failed undo counts as a failed execution.
  The three element types are parameters: any Task or Block whose outcomes include done and failed.
outcomes: [succeeded, failed]
params:
  plan_type: {type: str, default: relay, doc: "plans the motion (outcomes done | failed)"}
  plan_params: {type: dict, default: {}}
  execute_type: {type: str, default: relay, doc: "runs the plan (outcomes done | failed)"}
  execute_params: {type: dict, default: {}}
  check_type: {type: str, default: relay, doc: "verifies the effect (outcomes done | failed)"}
  check_params: {type: dict, default: {}}
  undo_type: {type: str, default: relay, doc: "undoes the step's effect before a redo (outcomes done | failed)"}
  undo_params: {type: dict, default: {}}
  max_plan_failures: {type: int, default: 5, range: [1, 100]}
  max_execute_retries: {type: int, default: 2, range: [0, 100]}
  max_check_retries: {type: int, default: 1, range: [0, 100]}
children:
  plan: {type: $plan_type, params: $plan_params}
  execute: {type: $execute_type, params: $execute_params}
  check: {type: $check_type, params: $check_params}
  undo: {type: $undo_type, params: $undo_params}
  plan_watcher: {type: plan_watcher, params: {max_failures: $max_plan_failures, skip_target: self}}
  execute_watcher: {type: execute_watcher, params: {max_retries: $max_execute_retries, skip_target: self}}
  verify_watcher: {type: verify_watcher, params: {max_retries: $max_check_retries, skip_target: self}}
subscriptions:
  - self.start -> plan_watcher.start
  - self.start -> execute_watcher.start
  - self.start -> verify_watcher.start
  - self.start -> plan.start
  - plan.failed -> plan_watcher.failed
  - plan.done -> plan_watcher.succeeded
  - plan_watcher.replan -> plan.start
  - plan.done -> execute.start
  - execute.failed -> execute_watcher.failed
  - execute.done -> execute_watcher.succeeded
  - execute_watcher.retry -> plan.start
  - execute.done -> check.start
  - check.failed -> verify_watcher.failed
  - check.done -> verify_watcher.succeeded
  - verify_watcher.retry -> undo.start
  - undo.done -> plan.start
  - undo.failed -> execute_watcher.failed
  - check.done -> self.succeeded
