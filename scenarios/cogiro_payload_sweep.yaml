# How the three controllers of the seed paper (Lamaury et al., IROS 2013, Table I) cope with
# the payload: its mass (none up to 300 kg, 3.3 times the platform) times the offset of its COM
# along x, on a short pick-and-move so the 45 runs take minutes:
#   cdpr-drake sweep scenarios/cogiro_payload_sweep.yaml --out results/payload_sweep --workers 2
# The robot, the true friction and the controllers are those of cogiro_pick_and_place.yaml;
# every controller's nominal model is the platform without the payload, so the payload is
# what the feedforward gets wrong and what the adaptive controller has to learn.
robot:
  name: cogiro
plant:
  time_step: 0.0005
  friction:                   # the truth (as in cogiro_pick_and_place.yaml)
    viscous: [0.020, 0.018, 0.022, 0.020, 0.019, 0.021, 0.020, 0.018]   # N m s / rad
    dry: [2.0, 1.8, 2.2, 2.1, 1.9, 2.0, 2.3, 1.7]                       # N m
    mu: 1000.0
payload:                      # swept: mass and com[0]
  mass: 110.0                 # kg
  com: [0.0, 0.0, -0.30]      # m from P, platform frame
  box: [1.2, 0.8, 0.3]        # m
  pick_time: 0.5              # s: lifted over 0.5-1.0 s, at rest
  drop_time: 100.0            # s: after the end (carried to the end)
  transition: 0.5             # s
trajectory:                   # rest, then a 2.5 s minimum-jerk move of 1.87 m (peak 1.7 m/s^2)
  - {time: 0.0, pose: [-1.0, -0.5, 1.5, 0.0, 0.0, 0.0]}
  - {time: 1.5, pose: [-1.0, -0.5, 1.5, 0.0, 0.0, 0.0]}
  - {time: 4.0, pose: [0.5, 0.5, 2.0, 0.0, 0.0, 0.0]}
  - {time: 5.0, pose: [0.5, 0.5, 2.0, 0.0, 0.0, 0.0]}
controllers:
  pd: !JointPDConfig
    kp: 30.0
    kd: 1.0
  feedforward: !DualSpaceFeedforwardConfig
    kp: 30.0
    kd: 1.0
    nominal: {viscous: [0.03], dry: [1.2], mu: 1000.0}
  adaptive: !DualSpaceAdaptiveConfig   # Table II settings
    kp: 30.0
    kd: 1.0
    nominal: {viscous: [0.03], dry: [1.2], mu: 1000.0}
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
    s_x_form: unit_consistent
controller: adaptive          # overridden by the sweep's `controller` axis
control_period: 0.0005
tension_method: polygon
duration: 5.0                 # s
logging_period: 0.001
sweep:                        # 5 x 3 x 3 = 45 runs
  grid:
    payload.mass: [0.0, 50.0, 110.0, 200.0, 300.0]     # kg
    "payload.com[0]": [-0.3, 0.0, 0.3]                 # m, COM offset along x
    controller: [pd, feedforward, adaptive]
