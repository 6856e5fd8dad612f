# A crew procedure in the style of an ISS procedure (numbered steps, an object each, and the
# check that ends it): `ground procedure import` makes a Block of the steps the robot's library
# does, and names the ones it cannot (step 9 here: the crew logs it, the robot has no task for it).
title: Remove the CTB from rack bay lower-left
steps:
  - {step: 1, action: go to, object: rack, slot: lower-left, check: the bay is in view}
  - {step: 2, action: locate, objects: [restraint, ctb], check: both markers seen}
  - {step: 3, action: position at, object: ctb}
  - {step: 4, action: release, object: restraint, check: the strap swings free}
  - {step: 5, action: tare wrist}
  - {step: 6, action: grasp, object: ctb, check: fingers closed on the front handle}
  - {step: 7, action: pull out, object: ctb, check: the bag is 30 cm out}
  - {step: 8, action: verify held, object: ctb}
  - {step: 9, action: log stowage change, object: ctb}
  - {step: 10, action: lift, object: ctb, check: the bag's front raised off the shelf}
  - {step: 11, action: carry clear, object: ctb, slot: lower-left, check: the bag hangs in the hand}
