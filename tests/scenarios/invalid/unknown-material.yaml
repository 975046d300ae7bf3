# Refused: a material the library does not have.
name: unknown-material
arm: kinova_gen3
gripper: robotiq_2f85
objects:
  - {material: steel_can, expect: metal}
  - {material: unobtainium, expect: metal}
