# Bad sample streams on the first squeeze of objects 0-9: the estimator refuses each with a
# reason (never a made-up estimate) and the object is squeezed again, or rejected with a reason
# (a slipped object is gone from the gripper). Objects 10-11 have no fault.
name: fault-bad-streams
config: tests/scenarios/files/cell_fast_timeouts.yaml
arm: kinova_gen3
gripper: robotiq_2f85
seed: 13
objects:
  - {material: small_box, expect: paper, repeat: 4}
  - {material: carton, expect: plastic, repeat: 4}
  - {material: steel_can, expect: metal, repeat: 4}
faults:
  - {kind: nan_samples, object: 0}
  - {kind: inf_samples, object: 1}
  - {kind: repeated_timestamps, object: 2}
  - {kind: backwards_timestamps, object: 3}
  - {kind: saturated_sensor, object: 4}
  - {kind: drop_samples, object: 5, fraction: 0.3}
  - {kind: slip, object: 6}
  - {kind: stream_stops, object: 7}
  - {kind: unreachable_pick, object: 8}
  - {kind: nan_samples, object: 9}
  - {kind: drop_samples, object: 9, fraction: 0.5}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
