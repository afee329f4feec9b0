# The paper's scenario cut to 3 s with a pick at 0.5 s and a drop at 2.0 s: an override layered on
# scenarios/cogiro_pick_and_place.yaml by tests/test_integration_accuracy.py and benchmarks/integration.py.
duration: 3.0
payload: {pick_time: 0.5, drop_time: 2.0, transition: 0.5}
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 0.2, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 1.4, pose: [0.2, -0.15, 1.1, 0.0, 0.0, 0.03]}
  - {time: 2.4, pose: [-0.1, 0.1, 1.05, 0.02, -0.01, 0.0]}
  - {time: 3.0, pose: [-0.1, 0.1, 1.05, 0.02, -0.01, 0.0]}
