# Fails on purpose (the runner must say which expectation failed, for which object): metal goes
# to the metal bin, but the scenario expects the too_stiff bin for object 1.
name: wrong-bin-expected
arm: kinova_gen3
gripper: robotiq_2f85
seed: 16
objects:
  - {material: steel_can, expect: metal}
  - {material: steel_can, expect: metal, bin: too_stiff}
expect:
  accuracy_min: 1.0
