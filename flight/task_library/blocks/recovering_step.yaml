doc: >
  A supervised Affordance Task step whose check has one more rung before help (better than the
  paper): plan, execute, check, each watched; a failed plan is replanned (5 failures: pause and
  ask); a failed execution is replanned and retried (twice), but first ``look`` may see that it
  did its work anyway (a press stopped for its force may have let the strap go: pressed again,
  it would chase the swung buckle); a third failed execution runs the recovery (a press stopped
  for its force each time meets the housing: the estimate is off, so feel around it), a fourth
  asks; a failed check redoes the step once, then runs the recovery (e.g. a tactile search),
  and asks only if the check still fails.
outcomes: [succeeded, failed]
params:
  plan_type: {type: str, default: relay}
  plan_params: {type: dict, default: {}}
  execute_type: {type: str, default: relay}
  execute_params: {type: dict, default: {}}
  check_type: {type: str, default: relay}
  check_params: {type: dict, default: {}}
  recover_type: {type: str, default: relay}
  recover_params: {type: dict, default: {}}
  # after a failed execution, before it is retried: what looks whether the step did its work
  # anyway (usually the check again); done, the step succeeded. By default nothing looks
  look_type: {type: str, default: relay}
  look_params: {type: dict, default: {outcome: failed}}
  max_plan_failures: {type: int, default: 5, range: [1, 100]}
  max_execute_retries: {type: int, default: 2, range: [0, 100]}
  max_check_retries: {type: int, default: 1, range: [0, 100]}
children:
  plan: {type: $plan_type, params: $plan_params}
  execute: {type: $execute_type, params: $execute_params}
  check: {type: $check_type, params: $check_params}
  look_first: {type: $look_type, params: $look_params}
  recover: {type: $recover_type, params: $recover_params}
  plan_watcher: {type: plan_watcher, params: {max_failures: $max_plan_failures, skip_target: self}}
  execute_watcher: {type: recover_watcher, params: {max_retries: $max_execute_retries, skip_target: self}}
  verify_watcher: {type: recover_watcher, params: {max_retries: $max_check_retries, skip_target: self}}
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
  - execute_watcher.retry -> look_first.start
  - execute_watcher.recover -> recover.start
  - look_first.done -> self.succeeded
  - look_first.failed -> plan.start
  - execute.done -> check.start
  - check.failed -> verify_watcher.failed
  - check.done -> verify_watcher.succeeded
  - verify_watcher.retry -> plan.start
  - verify_watcher.recover -> recover.start
  - recover.done -> check.start
  - recover.failed -> verify_watcher.failed
  - check.done -> self.succeeded
