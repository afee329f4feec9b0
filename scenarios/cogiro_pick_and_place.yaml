# The seed paper's experiment (Lamaury et al., IROS 2013, Section V): CoGiRo carries a 110 kg
# pallet picked at t1 = 19 s and dropped at t2 = 40 s along the pick-and-place of Fig. 5, with
# three controllers compared in Table I, and a fourth beyond the paper (composite adaptation from
# the cable-tension sensors). The plant is the truth; each controller's nominal model is what
# the paper's team knew: the CAD platform without the pallet, friction coefficients off
# from the truth, motor inertia neglected (no controller models it).
robot:
  name: cogiro                # CoGiRo's measured data sheet (cdpr_drake/data/cogiro.yaml)
plant:
  time_step: 0.0005           # discrete plant step [s], implicit in the winch friction
  friction:                   # the truth, within Table II's bounds (F_s <= 5 N m, F_v <= 0.03)
    viscous: [0.020, 0.018, 0.022, 0.020, 0.019, 0.021, 0.020, 0.018]   # N m s / rad
    dry: [2.0, 1.8, 2.2, 2.1, 1.9, 2.0, 2.3, 1.7]                       # N m
    mu: 1000.0
payload:                      # the pallet, carried by the crane fork under the platform
  mass: 110.0                 # kg (the paper's Delta m = 120 %)
  com: [0.0, 0.0, -0.30]      # m from P, platform frame
  box: [1.2, 0.8, 0.3]        # m, uniform box inertia at the COM
  pick_time: 19.0             # s (t1); the lift takes `transition`
  drop_time: 40.0             # s (t2)
  transition: 1.0             # s
controllers:
  pd: !JointPDConfig                # Table I "no feedforward"
    kp: 30.0
    kd: 1.0
  feedforward: !DualSpaceFeedforwardConfig
    kp: 30.0
    kd: 1.0
    nominal:                  # CAD platform (91.058 kg) without the pallet
      viscous: [0.03]         # +50 % of the truth's 0.02
      dry: [1.2]              # -40 % of the truth's 2.0
      mu: 1000.0
  adaptive: &table_ii !DualSpaceAdaptiveConfig   # Table II settings
    kp: 30.0
    kd: 1.0
    nominal:                  # initial estimates: the feedforward's nominal model
      viscous: [0.03]
      dry: [1.2]
      mu: 1000.0
    gamma_dry: 0.5
    gamma_viscous: 0.0001
    gamma_x: [120.0, 10.0, 10.0, 10.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]
    dry_bounds: [0.0, 5.0]
    viscous_bounds: [0.0, 0.03]
    lower_x: [0.0, -250.0, -250.0, -250.0, -150.0, -150.0, -150.0, -150.0, -150.0, -150.0]
    upper_x: [600.0, 250.0, 250.0, 50.0, 150.0, 150.0, 150.0, 150.0, 150.0, 150.0]
    lambda0: 10.0
    delta_q: 0.001
    delta_x: 0.1
    s_x_form: unit_consistent # s_x = J^+ R s_q; or as_printed (s_x = J^+ s_q, the text)
  composite: !DualSpaceCompositeAdaptiveConfig   # beyond the paper: the adaptive controller,
    <<: *table_ii             # its estimates also driven by the tension sensors' prediction error
    kappa: 0.002              # weight of the prediction term
    bandwidth: 30.0           # rad/s, of the low-pass H(s) = a / (s + a) on both sides
controller: adaptive          # the one `cdpr-drake simulate` runs; `compare` runs them all
control_period: 0.0005        # s (2 kHz)
tension_method: polygon
duration: 60.0                # s
logging_period: 0.001         # s
