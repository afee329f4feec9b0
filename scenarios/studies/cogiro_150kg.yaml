# Held out, not fitted: the adaptive controller's estimate of the unloaded platform at the end
# of the run (after the drop; the paper, Section V-C: 150 kg for 93 kg, "may be due to
# non-modeled frictions induced by the drawing point eyelets"), on the calibrated CoGiRo and
# with each candidate explanation changed. Run by `make fidelity` (cdpr-drake study
# scenarios/studies/cogiro_150kg.yaml --out results/fidelity/mass --table docs/fidelity): the fit
# runs first (in OUT/fit) and its values are layered on the base (the candidates then run on the
# robot just fitted, in a folder of their own).
base: ../cogiro_realistic.yaml
fit: cogiro_table_i_fit.yaml
table: final_mass_estimate
controllers: [adaptive]
errors: encoder_estimate
cases:
  - {effect: calibrated, level: cogiro_realistic.yaml, text: ""}
  - {effect: eyelet friction, level: none (mu 0), text: "{plant: {drawing_point_friction: {coefficient: 0.0}}}"}
  - {effect: eyelet friction, level: mu 0.5, text: "{plant: {drawing_point_friction: {coefficient: 0.5}}}"}
  # The paper's adaptive law reads no tension sensor: where it sits cannot matter to it.
  - {effect: tension sensor, level: at the platform, text: "{plant: {tension_sensors: {at: platform}}}"}
  - {effect: cables, level: rigid, text: "{plant: {cables: !RigidCables {}}}"}
  - {effect: geometry errors, level: 10 mm, text: "{plant: {geometry_error: {exit_points_std: 0.01, attachment_points_std: 0.01, seed: 1}}}"}
