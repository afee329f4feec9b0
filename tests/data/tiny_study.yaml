# An ablation small enough for a test: two cases of two controllers on a 0.3 s base
# (tests/test_fidelity.py: the same table on 2 local workers and on a Dask LocalCluster).
base: tiny_study_scenario.yaml
controllers: [pd, feedforward]
errors: true_pose
cases:
  - {effect: rigid, level: tiny base, text: ""}
  - {effect: sensor delay, level: 1 sample, text: "{faults: {sensor_delay_samples: 1}}"}
