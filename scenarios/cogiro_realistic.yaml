# The seed paper's experiment (Lamaury et al., IROS 2013, Section V) on a plant richer than the
# controllers' model: elastic cables, capstan friction at the drawing points, calibration errors
# of the geometry, cable force sensors, 20-bit encoders read one control period late. The
# controllers, their nominal models and the trajectory are the paper scenario's
# (cogiro_pick_and_place.yaml); the controllers still believe rigid cables, frictionless
# drawing points and the nominal geometry. Each value below is SOURCED or ASSUMED (CoGiRo's rope
# modulus, damping, drum-side lengths, eyelet friction, sensor placement and calibration accuracy
# are not published).
robot:
  name: cogiro                # CoGiRo's measured data sheet (cdpr_drake/data/cogiro.yaml)
plant:
  time_step: 0.0005           # discrete plant step [s] (elastic: linearly implicit, cables.py)
  friction:                   # the truth, within Table II's bounds (F_s <= 5 N m, F_v <= 0.03)
    viscous: [0.020, 0.018, 0.022, 0.020, 0.019, 0.021, 0.020, 0.018]   # N m s / rad
    dry: [2.0, 1.8, 2.2, 2.1, 1.9, 2.0, 2.3, 1.7]                       # N m
    mu: 1000.0
  cables: !ElasticCables
    # EA [N]. SOURCED: CoGiRo's cable sheet (cdpr_drake/data/cogiro.yaml): 4 mm non-rotating
    # steel rope, metallic cross-section 8.2051e-6 m^2, Young's modulus 17-120 GPa (uncertain),
    # i.e. EA 1.4e5-9.8e5 N. FITTED TO TABLE I within that range (docs/fidelity/fit.md: the
    # no-feedforward and feedforward columns, which barely depend on it: their J is 0.283 at
    # 2.5e5 N, 0.291 at 4e5 N, 0.296 at 7e5 N; 1.56e5 N, J 0.273, was refused: the controllers'
    # forward kinematics fails under the pallet): EA = 2.5e5 N (E = 30 GPa; k = EA / L ~ 17 kN/m
    # for 15 m of cable).
    axial_stiffness: [2.5e5]
    # beta [s], c = beta k. ASSUMED: damping ratio beta w / 2 ~ 10 % at the 3-4 Hz cable modes
    # (rope, pulleys, belt and drive together). With 5e-3 s (~5 %) the paid-out cables oscillate
    # at 3.6 Hz under the capstan coupling and go slack (README, "A realistic plant").
    damping: [1.0e-2]
    # d [m]. ASSUMED: each winch at the foot of its post, the cable running down the post from
    # the exit point (z ~ 5.4 m) to the drum.
    drum_side_length: [5.0]
    # rho [kg/m]. SOURCED: the same sheet's linear density of the 4 mm rope; lumped at the ends
    # (half of each chord on the platform, 2.4 kg in all; the rest with the winches).
    linear_mass: [0.064]
  drawing_point_friction:
    # mu. FITTED TO TABLE I in [0, 0.3] (docs/fidelity/fit.md: the no-feedforward and
    # feedforward columns): 0.08, between a bearing pulley (~0.04) and a steel ring (~0.16) for
    # rope on metal. 0.25 (mu beta ~ 0.48 at beta ~ 1.9 rad) is what an unloaded mass estimate of
    # 150 kg for 93 kg (the paper, Section V-C) would need if all of the bias were capstan loss;
    # it does not produce it here (README, "Which unmodelled effect moves which Table I cell").
    coefficient: 0.08
    winch_directions: [[0.0, 0.0, -1.0]]   # ASSUMED: straight down the post
    sliding_speed: 0.001      # v0 [m/s] of sigma = tanh(r q_dot / v0). ASSUMED
  tension_sensors:            # SOURCED: a force sensor on every cable (t_max = 5000 N, their range)
    at: drum                  # ASSUMED: between winch and drawing point
    noise_std: 2.0            # N. ASSUMED: 0.04 % of the 5 kN range
    bias: [0.0]               # N
    resolution: 0.5           # N. ASSUMED
    seed: 7
  # ASSUMED: the encoders homed at the initial pose under its static load, as a real robot is
  # (cdpr_drake/truth/homing.py; `unstretched` reads each cable's static stretch as an offset).
  encoder_homing: under_load
  geometry_error:             # ASSUMED: 2-5 mm calibration errors (the issue's range)
    exit_points_std: 0.003    # m, each coordinate of each A_i (pulley exit points move with the cable)
    attachment_points_std: 0.002   # m, each coordinate of each B_i
    seed: 1
payload:                      # the pallet, carried by the crane fork under the platform
  mass: 110.0                 # kg (the paper's Delta m = 120 %)
  com: [0.0, 0.0, -0.30]      # m from P, platform frame
  box: [1.2, 0.8, 0.3]        # m, uniform box inertia at the COM
  pick_time: 19.0             # s (t1); the lift takes `transition`
  drop_time: 40.0             # s (t2)
  transition: 0.3             # s. FITTED TO TABLE I in [0.3, 3] (the adaptive column), at the end of its range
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
    # Table II's Gamma_x x 4.125, FITTED TO TABLE I in [1, 44.4] (the adaptive column; 1: the
    # unit-consistent s_x = J^+ R s_q, 44.4: the printed s_x = J^+ s_q in effect).
    gamma_x: [495.0, 41.25, 41.25, 41.25, 4125.0, 4125.0, 4125.0, 4125.0, 4125.0, 4125.0]
    dry_bounds: [0.0, 5.0]
    viscous_bounds: [0.0, 0.03]
    lower_x: [0.0, -250.0, -250.0, -250.0, -150.0, -150.0, -150.0, -150.0, -150.0, -150.0]
    upper_x: [600.0, 250.0, 250.0, 50.0, 150.0, 150.0, 150.0, 150.0, 150.0, 150.0]
    lambda0: 10.0
    delta_q: 0.001
    delta_x: 0.1
    s_x_form: unit_consistent # s_x = J^+ R s_q; or as_printed (s_x = J^+ s_q, the text)
  composite: &composite !DualSpaceCompositeAdaptiveConfig   # beyond the paper (README, "Composite adaptation")
    <<: *table_ii             # the adaptive controller, its estimates also driven by the
    kappa: 0.002              # prediction error of the measured tensions (weight kappa)
    bandwidth: 30.0           # rad/s, of the low-pass H(s) = a / (s + a) on both sides
    drawing_point_friction:   # the capstan mu as a 27th estimate (README, "Composite adaptation")
      sensors_at: drum        # where plant.tension_sensors are
      gamma: 0.002
      bounds: [0.0, 0.5]      # mu >= 0: a capstan only dissipates; 0.5: about dry steel on steel. ASSUMED
      delta: 0.01
      initial: 0.0            # frictionless drawing points, the 26-parameter model's belief
      winch_directions: [[0.0, 0.0, -1.0]]   # believed: straight down the post, as the plant's
      sliding_speed: 0.001    # m/s, v0 of tanh(r q_dot / v0), as the plant's
      compensate: true        # the motors pay the loss, tau_ff += R (t_drum - t)
  # Stretch-aware (docs/studies/true_pose.md): the same controllers believing elastic cables,
  # their forward kinematics on the chords the measured tensions imply and their motor
  # references winding in the stretch (cdpr_drake/stretch.py). EA and d as the plant's: ASSUMED
  # known (a tensile test of the rope, the winch positions).
  adaptive+elastic: !DualSpaceAdaptiveConfig
    <<: *table_ii
    elasticity: &belief
      axial_stiffness: 2.5e5
      drum_side_length: 5.0
      # ASSUMED: the controller is told the payload schedule (the pallet's mass, COM, inertia,
      # pick and drop times and transfer, the `payload` section) and feeds it forward.
      payload_schedule: true
  composite+elastic: !DualSpaceCompositeAdaptiveConfig
    <<: *composite
    elasticity: *belief
  # The adaptive and composite controllers with active damping of the ringing from the tension
  # sensors (docs/studies/damping.md; the gains: config.scenario.DampingConfig's defaults, with
  # the joint damping K_d they were designed with).
  adaptive+damping: !DualSpaceAdaptiveConfig
    <<: *table_ii
    kd: 7.0
    damping: &damping
      drawing_point_friction: # believed (identified on the robot): the plant's; the sensors are at the drum
        coefficient: 0.08
        winch_directions: [[0.0, 0.0, -1.0]]
        sliding_speed: 0.001
  composite+damping: !DualSpaceCompositeAdaptiveConfig
    <<: *composite
    kd: 7.0
    damping:
      <<: *damping
      high_pass: 0.4          # Hz: its estimate's spread after the pick 1.8 kg (4.1 at 0.3), its ring-down within 1.4 s
                              # (docs/studies/damping.md)
  # Both: stretch-aware and damped (docs/studies/damping.md, eq. D8-D9): the damping's yield
  # answers only the tension the reference's model tensions (the told pallet's included) leave
  # unexplained, and the distribution's internal tensions reach the references low-passed.
  adaptive+elastic+damping: !DualSpaceAdaptiveConfig
    <<: *table_ii
    kd: 7.0
    elasticity: &damped_belief
      <<: *belief
      internal_tension_bandwidth: 20.0   # rad/s (eq. D8)
    damping: &damped_yield
      <<: *damping
      yield_to: unexplained
      high_pass: 0.2          # Hz: the yield no longer answers the transfer's planned tensions (eq. D9)
  composite+elastic+damping: !DualSpaceCompositeAdaptiveConfig
    <<: *composite
    kd: 7.0
    elasticity: *damped_belief
    damping: *damped_yield
controller: adaptive          # the one `cdpr-drake simulate` runs; `compare` runs them all
control_period: 0.0005        # s (2 kHz)
tension_method: polygon
duration: 60.0                # s
logging_period: 0.001         # s
faults:
  encoder_counts_per_turn: 1048576   # a 20-bit encoder (faults.ENCODER_20_BIT). ASSUMED
  sensor_delay_samples: 1            # the controller reads the encoders one period late. ASSUMED
