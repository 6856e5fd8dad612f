# The object dictionary: which fiducial sits where on which object (format: docs/contracts.md).
# Perception turns a marker pose into the object's centre with `object_in_marker`; the simulator
# places its printed markers from the same numbers (so a fault can move a marker away from them).
#
# Object frames: origin at the object's centre, +x out of the front face (towards the robot when
# it stands in front of the rack), +z up, +y = z cross x (the robot's right as it faces the rack).
# Marker frame: ArUco/IPPE_SQUARE, +x image right, +y image up, +z out of the printed face.
# `size` is the black square's edge; each marker has a white quiet zone of `quiet_zone` m around it.
#
# Geometry the templates need (object frame, m):
#   ctb (single CTB, 0.25 deep x 0.50 wide x 0.42 high): front face x = +0.125;
#     front handle, on the face's top edge: a bar along y from y=-0.07 to +0.07, centre
#     (0.170, 0, 0.23), radius 0.012 (0.033 m clear of the face, 0.008 above the top; grasp it
#     palm down, fingers curling down behind it); side handles: bars along x from x=-0.07 to +0.07,
#     centres (0, +-0.290, 0.12), radius 0.012.
#   restraint (the buckle housing at the strap's free end, 0.03 deep x 0.09 wide x 0.15 high):
#     front face x = +0.015; push button: front centre (0.021, 0, -0.03), radius 0.009, 6 mm proud,
#     pressed along -x (into the face), releases at 3 mm of travel (the world's buckle force, 15 N
#     nominal); once released a retractor pulls the strap to the robot's left (-y of this frame)
#     until the housing is clear of the bag (0.53 m for the nominal bag). The strap's face band
#     runs on the bag's face from the housing's side (x -0.0185..-0.0105, z -0.03 +- 0.02) to the wall.
aruco_dictionary: DICT_4X4_50
objects:
  ctb:
    template: ctb
    markers:
      - id: 7                       # front face, the robot's left of the handle
        size: 0.06
        quiet_zone: 0.012
        object_in_marker:
          position: [0.16, -0.12, -0.1255]
          rpy_deg: [-90, -90, 0]
      - id: 8                       # front face, the robot's right of the handle
        size: 0.06
        quiet_zone: 0.012
        object_in_marker:
          position: [-0.16, -0.12, -0.1255]
          rpy_deg: [-90, -90, 0]
  restraint:
    template: restraint_buckle
    markers:
      - id: 3                       # buckle housing front face, above the push button
        size: 0.05
        quiet_zone: 0.01
        object_in_marker:
          position: [0.0, -0.035, -0.0155]
          rpy_deg: [-90, -90, 0]
  # the other bags of the rack, one object per slot's bag (a bag that is not the mission's target;
  # `inspect-rack` reports them): the same template and marker places as the ctb's front face
  bag_lower_left:
    template: ctb
    markers:
      - id: 10
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 11
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_lower_middle:
    template: ctb
    markers:
      - id: 12
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 13
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_lower_right:
    template: ctb
    markers:
      - id: 14
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 15
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_upper_left:
    template: ctb
    markers:
      - id: 16
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 17
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_upper_middle:
    template: ctb
    markers:
      - id: 18
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 19
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_upper_right:
    template: ctb
    markers:
      - id: 20
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 21
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  # rack two's bags, one object per slot's bag, as rack one's
  bag_rack2_lower_left:
    template: ctb
    markers:
      - id: 22
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 23
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_rack2_lower_middle:
    template: ctb
    markers:
      - id: 24
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 25
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_rack2_lower_right:
    template: ctb
    markers:
      - id: 26
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 27
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_rack2_upper_left:
    template: ctb
    markers:
      - id: 28
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 29
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_rack2_upper_middle:
    template: ctb
    markers:
      - id: 30
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 31
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  bag_rack2_upper_right:
    template: ctb
    markers:
      - id: 32
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
      - id: 33
        size: 0.06
        quiet_zone: 0.012
        object_in_marker: {position: [-0.16, -0.12, -0.1255], rpy_deg: [-90, -90, 0]}
  # rack two's labels: two plates on its front, one on each divider of its middle bay, 0.72 m over
  # its lower shelf (above a held bag's top, in the head cameras' view from in front of the
  # bay). The object is named as the rack; its frame is the rack's lower-middle slot frame (the
  # bay's open front, centred, on the shelf's top, +x out of the rack: shared/rack_map.py's
  # LABEL_SLOT): seen, it places every slot of the rack.
  rack2:
    template: rack_labels
    markers:
      - id: 40                      # on the middle bay's left divider, as the robot faces the rack
        size: 0.05
        quiet_zone: 0.01
        object_in_marker: {position: [0.435, -0.72, -0.002], rpy_deg: [-90, -90, 0]}
      - id: 41                      # on its right divider
        size: 0.05
        quiet_zone: 0.01
        object_in_marker: {position: [-0.435, -0.72, -0.002], rpy_deg: [-90, -90, 0]}
