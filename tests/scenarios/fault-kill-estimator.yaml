# The estimator process is SIGKILLed half-way through object 3's squeeze: the supervisor
# restarts it (cleaning the dead node's iceoryx2 resources), the squeeze times out and object 3
# is squeezed again (or rejected with a reason); the later objects sort normally.
name: fault-kill-estimator
config: tests/scenarios/files/cell_fast_timeouts.yaml
arm: kinova_gen3
gripper: robotiq_2f85
seed: 11
objects:
  - {material: steel_can, expect: metal, repeat: 3}
  - {material: small_box, expect: paper}
  - {material: small_bottle, expect: plastic, repeat: 3}
faults:
  - {kind: kill_estimator, object: 3, phase: squeezing}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
