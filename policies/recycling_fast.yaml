# sortcell policy for the fast Gen3 + 2F-85 cell (config/cell_fast.yaml): the default policy's
# classes, for a squeeze that tells eta from K within its compression and decides early.
#
# WHY THE SAME RANGES HOLD AT 131 mm/s
#   The classes below read only the Hunt-Crossley K, eta and n (and, for "too stiff", the
#   maximum strain and the linear modulus). In the model stress = strain^n (K + eta rate) those
#   three do not depend on the squeeze speed. A constant-speed squeeze at 131 mm/s cannot tell
#   them apart (its K is K + eta rate, about six times the paper's K); the fast cell's squeeze
#   slows down from 131.33 to 40 mm/s once the force reaches 32 N, and the estimator fits the
#   compression at both rates (skills::estimate: speed segments), so K, eta and n come out as at
#   1.6 mm/s. Items that never reach 32 N (the bottles) are squeezed at 131.33 mm/s throughout
#   and keep contact on the release, which separates eta from K as at 1.6 mm/s. The ranges, and
#   where each number comes from, are those of policies/recycling.yaml (see its header).
#   The linear modulus and the maximum strain do depend on the speed and on where the squeeze
#   stops; the "too stiff" bounds leave a factor of ten to the cans at 131 mm/s.
#
# made_for: the squeeze these ranges were checked with; `sortcell policy check --config` and
#   `sortcell run` warn when the cell's squeeze differs.
# decision: the early decision (config squeeze.early_decision): the squeeze stops once the
#   estimate plus and minus `sigmas` standard errors lies inside one class box (clear of every
#   dead band). 4 standard errors: no wrong early decision in 800 simulated grasps of the waste
#   set (skills/tests/fast.rs, and BENCHMARKS.md for the line).
#
# The schema is that of policies/recycling.yaml (see its header).

made_for:
  speed_mm_s: 131.33
  speed_changes:
    - {at_force_n: 32, not_before_strain: 0.08, speed_mm_s: 40}
decision:
  sigmas: 4

version: 1               # file format version; only 1 exists
reject_bin: reject       # bin for `unknown` (estimates that match no class)
classes:
  - id: too_stiff
    bin: too_stiff
    priority: 1
    description: barely deforms at the gripper's force (glass jars, solid blocks)
    match:
      - max_strain: {max: 0.05}
      - linear_modulus_pa: {min: 5.0e5}
  - id: paper
    bin: paper
    priority: 2
    description: paper and cardboard
    match:
      - hc_k_pa: {min: 9000, max: 26000}     # boxes 13106-15569; below 9000 is unknown (foam?)
        hc_eta_pa_s: {min: 12500}            # high damping, like cartons
        hc_n: {min: 0.15, max: 0.58}         # 0.30-0.46; cartons start at 0.61 (midpoint 0.595)
  - id: plastic
    bin: plastic
    priority: 2
    description: PET and plastic, beverage cartons included
    match:
      - hc_k_pa: {min: 9000, max: 26000}     # 17711-19898
        hc_n: {min: 1.45}                    # 2.55-5.40; dead band 1.35-1.45 to cartons
      - hc_k_pa: {min: 9000, max: 26000}     # 16893
        hc_eta_pa_s: {min: 12500}            # 28056
        hc_n: {min: 0.61, max: 1.35}         # 0.77; the geometric midpoint to small_bottle 2.55 is 1.40
  - id: metal
    bin: metal
    priority: 2
    description: sheet-metal containers (aluminium and steel cans)
    match:
      - hc_k_pa: {min: 27000, max: 1.0e5}    # 35705-44303; above 1e5 Pa is unknown
