# Fitting the parameters the seed paper (Lamaury et al., IROS 2013) does not give to its Table I:
# minimise J = RMS over the cells of log(sim / paper) (cdpr_drake/studies/paper_fit.py), first the plant
# on the no-feedforward and feedforward columns (no adaptation gain enters them), then the task
# and the adaptation on the adaptive column with the plant fixed. Every parameter is set in
# every run (its `start`, the first guess, until its stage), so the result does not depend on
# the values the base holds for them: cogiro_realistic.yaml holds this fit's result. Each
# parameter's range is what is physically plausible, with the reason; the fit never leaves it.
# The base is the realistic CoGiRo; what is not fitted keeps its value there (damping, drum-side length 5 m, which only
# scales k = EA / (chord + d) and so trades against EA, the sensors, the calibration errors,
# the 20-bit encoders and the 1-sample delay, whose effects the ablation shows to be below 5 %).
# Run by `make fidelity` (before the 150 kg candidates), or alone: cdpr-drake study
# scenarios/studies/cogiro_table_i_fit.yaml --out results/fidelity/fit --table docs/fidelity.
base: ../cogiro_realistic.yaml
errors: encoder_estimate
parameters:
  - name: EA
    path: plant.cables.axial_stiffness
    grid: [2.5e+5, 7.0e+5]
    range: [1.4e+5, 9.8e+5]
    log: true
    start: 5.0e+5           # the first guess (E = 61 GPa)
    reason: "CoGiRo's 4 mm non-rotating steel rope, metallic section 8.2e-6 m^2 times a rope modulus of 17-120 GPa (cdpr_drake/data/cogiro.yaml)"
  - name: drawing-point mu
    path: plant.drawing_point_friction.coefficient
    grid: [0.08, 0.25]
    range: [0.0, 0.3]
    start: 0.25             # the first guess (all of 150 kg as capstan loss)
    reason: "rope on a bearing pulley (~0.04) up to rope on a steel ring (~0.16) or an eyelet, 0.25 being what a 150 kg unloaded estimate would need; 0.3 allows a dry eyelet"
  - name: transfer duration
    path: payload.transition
    grid: [0.3, 1.0, 3.0]
    range: [0.3, 3.0]
    log: true
    start: 1.0              # the paper scenario's, until the second stage fits it
    reason: "how long the crane fork takes to load and unload the 110 kg pallet (minimum-jerk), not given by the paper: from a quick hand-off (0.3 s) to a slow set-down (3 s)"
  - name: effective Gamma_x factor
    path: controllers.adaptive.gamma_x
    scales: [120.0, 10.0, 10.0, 10.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]
    grid: [1.0, 6.6, 44.0]
    range: [1.0, 44.4]
    log: true
    start: 1.0              # Table II's Gamma_x, until the second stage fits it
    reason: "Table II's Gamma_x times a factor between the unit-consistent s_x = J^+ R s_q (1) and the printed s_x = J^+ s_q (1/r = 44.4, r = 0.0225 m)"
stages:
  - {name: plant, controllers: [pd, feedforward], parameters: [EA, drawing-point mu]}
  - {name: task and adaptation, controllers: [adaptive], parameters: [transfer duration, effective Gamma_x factor]}
refine: {rounds: 1, step: 1.6}
