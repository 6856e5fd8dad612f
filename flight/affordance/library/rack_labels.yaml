# A rack's labels: marker plates fixed to its front (ops/objects.yaml, the object named as the
# rack). A landmark, not something the hands work on: no waypoints. Object frame: the rack's
# lower-middle slot frame (its middle bay's open front, centred, on the lower shelf's top, +x out
# of the rack, +z up). Its only collision shapes are the two plates (7 cm square, 4 mm thick):
# the rack itself is the map's.
name: rack_labels
description: marker plates on a rack's front, placing the rack's slots
collision:
  - {name: left_plate, shape: box, extents: [0.004, 0.07, 0.07], position: [0.0, -0.435, 0.72]}
  - {name: right_plate, shape: box, extents: [0.004, 0.07, 0.07], position: [0.0, 0.435, 0.72]}
waypoint_sets: {}
