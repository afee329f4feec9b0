# Which unmodelled effect moves which cell of the seed paper's Table I (Lamaury et al., IROS
# 2013): an ablation from the rigid paper scenario. Each case is one scenario override text
# (as --scenario-text) layered on `base`, run for every controller; each of the 12 cells is
# reported as its change from the rigid run [%]. Run it and write the table and figure with
#   make fidelity
# (cdpr-drake study scenarios/studies/cogiro_fidelity.yaml --out results/fidelity --table docs/fidelity;
#  resumes case by case, run by run).
base: ../cogiro_pick_and_place.yaml
controllers: [pd, feedforward, adaptive]
# The paper measured no pose: Table I is the encoder estimate e_x = J^+ R e_q (Section V-B), so
# is this table (the true-pose errors are in each case's runs.csv beside it).
errors: encoder_estimate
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
  # Elastic cables (plant.cables: !ElasticCables), the rest rigid-paper. CoGiRo's cables
  # (cdpr_drake/data/cogiro.yaml): 4 mm non-rotating steel, metallic section 8.2e-6 m^2, Young's
  # modulus of the rope 17-120 GPa (uncertain), so EA = 1.4e5 to 9.8e5 N; damping 0.01 s and a
  # drum-side length of 5 m (assumed, as in cogiro_realistic.yaml) unless the case says otherwise.
  - {effect: cable elasticity, level: EA 1.4e5 N, text: "{plant: {cables: !ElasticCables {axial_stiffness: [1.4e+5], drum_side_length: [5.0]}}}"}
  - {effect: cable elasticity, level: EA 5e5 N, text: "{plant: {cables: !ElasticCables {axial_stiffness: [5.0e+5], drum_side_length: [5.0]}}}"}
  - {effect: cable elasticity, level: EA 9.8e5 N, text: "{plant: {cables: !ElasticCables {axial_stiffness: [9.8e+5], drum_side_length: [5.0]}}}"}
  # Drum-side length d (drawing point to drum, down the post; assumed) at EA = 5e5 N: it
  # softens every cable, k = EA / L with L = chord + d.
  - {effect: drum-side length, level: d 10 m (EA 5e5 N), text: "{plant: {cables: !ElasticCables {axial_stiffness: [5.0e+5], drum_side_length: [10.0]}}}"}
  # Capstan friction at the drawing points, t_drum = t e^(mu beta sigma) (rigid cables): 0.16 a
  # stainless ring (3 mm UHMWPE, hobby measurements; a bearing pulley ~0.04), 0.25 what the
  # paper's 150 kg unloaded estimate would need if all of its bias were capstan loss.
  - {effect: drawing-point friction, level: mu 0.16, text: "{plant: {drawing_point_friction: {coefficient: 0.16}}}"}
  - {effect: drawing-point friction, level: mu 0.25, text: "{plant: {drawing_point_friction: {coefficient: 0.25}}}"}
  # Calibration errors: the truth's drawing and attachment points off the controllers' model by
  # seeded Gaussian offsets of this standard deviation per coordinate (CoGiRo's were measured
  # with a laser tracker: a few mm).
  - {effect: calibration errors, level: 2 mm, text: "{plant: {geometry_error: {exit_points_std: 0.002, attachment_points_std: 0.002, seed: 1}}}"}
  - {effect: calibration errors, level: 5 mm, text: "{plant: {geometry_error: {exit_points_std: 0.005, attachment_points_std: 0.005, seed: 1}}}"}
  # Everything above at its middle level.
  - {effect: all together, level: middle levels, text: "{faults: {encoder_counts_per_turn: 8192, sensor_delay_samples: 1}, plant: {cables: !ElasticCables {axial_stiffness: [5.0e+5], drum_side_length: [5.0]}, drawing_point_friction: {coefficient: 0.16}, geometry_error: {exit_points_std: 0.002, attachment_points_std: 0.002, seed: 1}}}"}
