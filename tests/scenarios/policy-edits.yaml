# The policy is edited while the line runs: before object 3 metal goes to the too_stiff bin (a
# valid edit, taken for the next object), before object 6 a broken file arrives (refused with
# its file, line and column in the log; the last good policy stays, so metal still goes to
# too_stiff).
name: policy-edits
arm: kinova_gen3
gripper: robotiq_2f85
seed: 14
objects:
  - {material: steel_can, expect: metal, bin: metal, repeat: 3}
  - {material: steel_can, expect: metal, bin: too_stiff, repeat: 6}
faults:
  - {kind: policy_edit, object: 3, file: tests/scenarios/files/policy_metal_to_too_stiff_bin.yaml}
  - {kind: policy_edit, object: 6, file: tests/scenarios/files/broken_policy.yaml}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
