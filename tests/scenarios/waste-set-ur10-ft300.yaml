# The waste-sorting set pressed on the table by the UR10 with the Robotiq FT300 at 30 mm/s
# (config/cell_ur10_ft300.yaml and its policy). No too-stiff item: at 30 mm/s a rigid block
# overloads the FT300 within one 10 ms sample, and a saturated stream is refused (rejected).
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
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
