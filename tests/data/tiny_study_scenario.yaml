# The paper's scenario cut to 0.3 s with the pallet lifted at once: the base of tiny_study.yaml
# (tests/test_fidelity.py runs that study on local workers and on a Dask cluster).
duration: 0.3
payload: {pick_time: 0.05, transition: 0.1}
