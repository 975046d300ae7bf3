# The supervisor (the orchestrator's process) is SIGKILLed during object 4's squeeze, with no
# clean-up of any kind; the line is started again on the same journal: its orphaned nodes have
# exited, their stale iceoryx2 resources are removed, and every object ends with exactly one
# record (object 4, which was in the gripper, is sorted again).
name: fault-kill-supervisor
config: tests/scenarios/files/cell_fast_timeouts.yaml
arm: kinova_gen3
gripper: robotiq_2f85
seed: 18
objects:
  - {material: carton, expect: plastic, repeat: 5}
  - {material: steel_can, expect: metal, repeat: 5}
faults:
  - {kind: kill_supervisor, object: 4}
expect:
  accuracy_min: 1.0
  outcomes_recorded: all
