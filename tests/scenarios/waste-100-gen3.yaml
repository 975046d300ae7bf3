# 100 objects of the waste-sorting set on the Kinova Gen3 + 2F-85 at 1.6 mm/s (also the
# scenario that `cargo bench -p sortcell --bench scenario` times).
name: waste-100-gen3
arm: kinova_gen3
gripper: robotiq_2f85
seed: 17
objects:
  - {material: small_box, expect: paper, repeat: 15}
  - {material: big_box, expect: paper, repeat: 14}
  - {material: carton, expect: plastic, repeat: 14}
  - {material: small_bottle, expect: plastic, repeat: 14}
  - {material: big_bottle, expect: plastic, repeat: 14}
  - {material: aluminium_can, expect: metal, repeat: 14}
  - {material: steel_can, expect: metal, repeat: 15}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
