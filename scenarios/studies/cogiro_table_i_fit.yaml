# Fitting the parameters the seed paper (Lamaury et al., IROS 2013) does not give to its Table I:
# minimise J = RMS over the cells of log(sim / paper) (cdpr_drake/paper_fit.py), first the plant
# on the no-feedforward and feedforward columns (no adaptation gain enters them), then the
# adaptive column with the plant fixed. Each parameter's range is what is physically plausible,
# with the reason; the fit never leaves it. Run with the ablation by `make fidelity`.
base: ../cogiro_pick_and_place.yaml
errors: encoder_estimate
parameters:
  - name: transfer duration
    path: payload.transition
    grid: [0.5, 2.0]
    range: [0.3, 3.0]
    reason: "how long the crane fork takes to load and unload the 110 kg pallet, not given by the paper: from a quick hand-off (0.3 s) to a slow set-down (3 s); minimum-jerk profile"
  - name: sensor delay
    path: faults.sensor_delay_samples
    grid: [1]
    range: [0, 4]
    integer: true
    reason: "computation and bus delay of a 2 kHz loop: 0 to 2 ms"
  - name: effective Gamma_x factor
    path: controllers.adaptive.gamma_x
    scales: [120.0, 10.0, 10.0, 10.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]
    grid: [1.0, 6.6, 44.0]
    range: [1.0, 44.0]
    log: true
    reason: "Table II's Gamma_x times a factor between the unit-consistent s_x = J^+ R s_q (1) and the printed s_x = J^+ s_q (1/r = 44)"
stages:
  - {name: plant, controllers: [pd, feedforward], parameters: [transfer duration, sensor delay]}
  - {name: adaptation, controllers: [adaptive], parameters: [effective Gamma_x factor]}
refine: {rounds: 2, step: 2.0}
