# Refused: a class the policy does not have.
name: unknown-class
arm: kinova_gen3
gripper: robotiq_2f85
objects:
  - {material: steel_can, expect: glass}
