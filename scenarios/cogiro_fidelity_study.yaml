# Which unmodelled effect moves which cell of the seed paper's Table I (Lamaury et al., IROS
# 2013): an ablation from the rigid paper scenario. Each case is one scenario override text
# (as --scenario-text) layered on `base`, run for every controller; each of the 12 cells is
# reported as its change from the rigid run [%]. Run it and write the table and figure with
#   make fidelity
# (python -m cdpr_drake.fidelity scenarios/cogiro_fidelity_study.yaml --out results/fidelity
#  --table docs/fidelity; resumes case by case, run by run).
base: cogiro_pick_and_place.yaml
controllers: [pd, feedforward, adaptive]
# The paper measured no pose: Table I is the encoder estimate e_x = J^+ R e_q (Section V-B).
# The sweep's runs.csv has the true-pose errors only, until it gains the est_* columns.
errors: true_pose
cases:
  - {effect: rigid, level: paper scenario, text: ""}
  # Encoder quantisation [counts per motor turn]. CoGiRo's encoders are "incremental" (Section
  # II); their resolution is not published. 2**20: a typical absolute encoder; 8192: a 2048-line
  # incremental encoder read in quadrature; 2048: a coarse bound. One count is 2 pi r / counts of
  # cable: 0.14 um, 17 um, 70 um (r = 0.0227 m).
  - {effect: encoder quantisation, level: 2^20 counts, text: "{faults: {encoder_counts_per_turn: 1048576}}"}
  - {effect: encoder quantisation, level: 8192 counts, text: "{faults: {encoder_counts_per_turn: 8192}}"}
  - {effect: encoder quantisation, level: 2048 counts, text: "{faults: {encoder_counts_per_turn: 2048}}"}
  # The controller reads encoders 1 or 2 control periods old (0.5, 1 ms at 2 kHz): the real
  # loop's computation and bus delay.
  - {effect: sensor delay, level: 1 sample, text: "{faults: {sensor_delay_samples: 1}}"}
  - {effect: sensor delay, level: 2 samples, text: "{faults: {sensor_delay_samples: 2}}"}
  # Everything above at its middle level.
  - {effect: all together, level: middle levels, text: "{faults: {encoder_counts_per_turn: 8192, sensor_delay_samples: 1}}"}
