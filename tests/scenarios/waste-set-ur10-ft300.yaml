# The waste-sorting set pressed on the table by the UR10 with the Robotiq FT300 at 30 mm/s
# (config/cell_ur10_ft300.yaml and its policy), and the too-stiff items: the press stops at its
# 250 N force limit (between two 10 ms samples, as the arm's force loop would) well inside the
# sensor's 300 N, having barely deformed them.
name: waste-set-ur10-ft300
arm: ur10
gripper: robotiq_ft300
seed: 8
objects:
  - {material: small_box, expect: paper, repeat: 3}
  - {material: big_box, expect: paper, repeat: 3}
  - {material: carton, expect: plastic, repeat: 3}
  - {material: small_bottle, expect: plastic, repeat: 3}
  - {material: big_bottle, expect: plastic, repeat: 3}
  - {material: aluminium_can, expect: metal, repeat: 3}
  - {material: steel_can, expect: metal, repeat: 3}
  - {material: glass_jar, expect: too_stiff, repeat: 2}
  - {material: solid_block, expect: too_stiff, repeat: 2}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
