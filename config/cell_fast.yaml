# sortcell cell configuration: Kinova Gen3 (7-DoF) with a Robotiq 2F-85, sorting at speed.
# The study's cell (config/cell.yaml) squeezes at 1.6 mm/s and sorts 0.77 objects per minute; this
# one squeezes at the 2F-85's fastest speed, slows down part-way so that the compression alone tells
# eta from K, stops once the policy's answer is certain, lifts the object while it squeezes (the
# bin is chosen during the lift) and carries it off without stopping at the lift's top.
# Measured: BENCHMARKS.md ("Fast sorting").
# Paths are relative to this file's folder. The journal and the plots go to out/<cell>/ in the
# working directory (`journal:` and `out_dir:` here, or --journal and --out, name others).
# Every pose is a TCP pose (the 2F-85 `tool_frame`) in the arm's `base_link` frame: metres and a
# unit quaternion (w, x, y, z). quat [0, 1, 0, 0] points the gripper straight down.
# All poses are checked by IK on robots/urdf/kinova_gen3_2f85.urdf when the config is loaded.

cell: fast1                      # cell name: isolates this cell's iceoryx2 services from others
arm: kinova_gen3                 # kinova_gen3 | ur10
gripper: robotiq_2f85            # robotiq_2f85 (Gen3) | onrobot_rg6, robotiq_ft300 (UR10)
policy: ../policies/recycling_fast.yaml  # the default classes, made for this squeeze, with its early decision

squeeze:
  speed_mm_s: 131.33             # the 2F-85's fastest (100 %) ...
  speed_changes:                 # ... then 40 mm/s once the force reaches 32 N (re-commanded),
    # but not before 8 % strain: the stress drops by eta x the change in rate
    - {at_force_n: 32, not_before_strain: 0.08, speed_mm_s: 40}
  # Why 32 N (bench throughput, 2F-85 counts, 164 squeezes): at 25 N the aluminium can changes
  # speed after about two samples and K comes out 7.2 % off on average; at 32 N 2.0 %, but 3 in
  # 10,000 boxes reach 32 N only near 80 % strain (no eta: sorted as metal); from 34 N more do.
  # Why not before 8 % strain: the aluminium can reaches 32 N at about 4 % strain, a handful of
  # samples in (the 2F-85 samples every 0.44 mm here, widths in 0.33 mm counts, and its current
  # counts are 1-1.6 N apart below 40 N): with no floor its K came out 5-16 % off in 14 of 30
  # grasps, noise or not; from 6 % 4 of 30 (5.2-5.9 %); from 8 % none (K within 3.2 %, eta
  # within 4.0 %; skills/tests/fast.rs). Softer items reach 32 N later than that and change
  # there as before. The force limit is 60 N (not 50 N) so that the stiffest cans reach the
  # floor before it (at 50 N and a 6 % floor, 4 in 10,000 stopped there, kept no eta and were
  # sorted as too stiff).
  target_strain: 0.8             # stop the compression at this strain ...
  force_limit_n: 60              # ... or at this force, whichever comes first (2F-85: <= 63.2 N)
  early_decision: true           # ... or once the policy's answer is certain (its `decision:`)
  lift_while_squeezing: true     # the arm lifts as soon as the jaws hold the object (5 N)

poses:
  pick: {position_m: [0.45, 0.0, 0.10], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}
  approach_height_m: 0.15        # the arm comes down on the object from this far above
  blend_radius_m: 0.05           # the carry leaves the lift 5 cm below its top, without stopping
  bins:
    paper:     {position_m: [0.10, 0.50, 0.25], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}
    plastic:   {position_m: [-0.20, 0.45, 0.25], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}
    metal:     {position_m: [0.10, -0.50, 0.25], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}
    too_stiff: {position_m: [-0.20, -0.45, 0.25], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}
    reject:    {position_m: [-0.40, 0.0, 0.25], quat_wxyz: [0.0, 1.0, 0.0, 0.0]}

timeouts:                        # wall-clock seconds: a dead or stalled process is caught by these
  object_s: 10
  pick_s: 5
  squeeze_s: 5
  estimate_s: 3
  place_s: 5
  node_start_s: 10

service_prefix: sortcell         # iceoryx2 services are <prefix>/<cell>/<arm>/<topic>
