# Load: 10,000 objects in one run (the UR10 + FT300, the fastest squeeze to simulate) finish
# with every outcome recorded once; the orchestrator keeps only bounded state per run (the
# journal is on disk, the plots keep at most 25 curves per class).
name: load-10k
arm: ur10
gripper: robotiq_ft300
seed: 15
objects:
  - {material: small_box, expect: paper, repeat: 1500}
  - {material: big_box, expect: paper, repeat: 1500}
  - {material: carton, expect: plastic, repeat: 1400}
  - {material: small_bottle, expect: plastic, repeat: 1400}
  - {material: big_bottle, expect: plastic, repeat: 1400}
  - {material: aluminium_can, expect: metal, repeat: 1400}
  - {material: steel_can, expect: metal, repeat: 1400}
expect:
  outcomes_recorded: all
