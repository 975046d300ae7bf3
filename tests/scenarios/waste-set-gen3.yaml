# The study's waste-sorting set on the Kinova Gen3 + Robotiq 2F-85 at 1.6 mm/s, every object
# twice, plus a material defined inline: everything must land in its class's bin.
name: waste-set-gen3
config: config/cell.yaml
arm: kinova_gen3
gripper: robotiq_2f85
policy: policies/recycling.yaml
seed: 7
objects:
  - {material: small_box, expect: paper, repeat: 2}
  - {material: big_box, expect: paper, repeat: 2}
  - {material: carton, expect: plastic, repeat: 2}
  - {material: small_bottle, expect: plastic, repeat: 2}
  - {material: big_bottle, expect: plastic, repeat: 2}
  - {material: aluminium_can, expect: metal, repeat: 2}
  - {material: steel_can, expect: metal, repeat: 2}
  - {material: glass_jar, expect: too_stiff}
  - {material: solid_block, expect: too_stiff}
  - material:                     # a material defined inline
      name: yogurt_cup
      hunt_crossley: {k_pa: 18500, eta_pa_s: 1500, n: 3.0}
      thickness_mm: 70
    expect: plastic
    repeat: 5
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
