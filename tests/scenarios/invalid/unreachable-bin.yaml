# Refused at start: the config's metal bin is out of the arm's reach.
name: unreachable-bin
config: tests/scenarios/files/cell_unreachable_bin.yaml
arm: kinova_gen3
gripper: robotiq_2f85
objects:
  - {material: steel_can, expect: metal}
