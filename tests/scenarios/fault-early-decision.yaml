# The fast cell (config/cell_fast.yaml: its early decision across the processes, the device node
# waiting for each verdict) with faults on its first squeezes: the estimator SIGKILLed while
# object 2 streams (the device node stops waiting for verdicts after 2 s, the squeeze fails on
# the estimator's death and object 2 is squeezed again), samples dropped, repeated and NaN
# (what the device node and the estimator count stays the same messages), a stream without its
# end. Every object gets one outcome; the ones squeezed again land in their bins.
name: fault-early-decision
config: config/cell_fast.yaml
arm: kinova_gen3
gripper: robotiq_2f85
seed: 21
objects:
  - {material: small_box, expect: paper, repeat: 3}
  - {material: steel_can, expect: metal, repeat: 3}
  - {material: aluminium_can, expect: metal, repeat: 2}
faults:
  - {kind: kill_estimator, object: 2, phase: squeezing}
  - {kind: drop_samples, object: 3, fraction: 0.3}
  - {kind: repeated_timestamps, object: 4}
  - {kind: nan_samples, object: 5}
  - {kind: stream_stops, object: 6}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
