"""logs.npz as `report.npz_bytes` writes it: np.load gives back every array bitwise, and only
the members that deflate well (times, counters, smooth references) are deflated; noise-like
measured signals are stored, since deflating them costs time for little size."""

import io
import zipfile

import numpy as np

from cdpr_drake.results import report


def arrays(rng):
    t = np.arange(12001) * 5e-3
    return {"pose_t": t, "pose": rng.normal(size=(12001, 6)),          # float64 noise: ~1.07x
            "fk_failures": np.zeros((12001, 1)), "ramp": np.outer(t, np.ones(8))}


def members(data: bytes) -> dict:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return {info.filename: info for info in archive.infolist()}


def test_npz_round_trips_bitwise_and_deflates_only_what_shrinks(rng):
    logs = arrays(rng)
    data = report.npz_bytes(logs)
    with np.load(io.BytesIO(data)) as loaded:
        assert sorted(loaded.files) == sorted(logs)
        for key, value in logs.items():
            assert loaded[key].dtype == value.dtype
            np.testing.assert_array_equal(loaded[key], value, err_msg=key)
    info = members(data)
    assert info["pose.npy"].compress_type == zipfile.ZIP_STORED
    for name in ("pose_t.npy", "fk_failures.npy", "ramp.npy"):
        assert info[name].compress_type == zipfile.ZIP_DEFLATED, name
        assert info[name].compress_size * report.NPZ_DEFLATE_RATIO <= info[name].file_size, name


def test_npz_level_zero_stores_and_ratio_zero_deflates_every_member(rng):
    logs = arrays(rng)
    stored, deflated = members(report.npz_bytes(logs, 0)), members(report.npz_bytes(logs, 1, 0.0))
    assert {i.compress_type for i in stored.values()} == {zipfile.ZIP_STORED}
    assert {i.compress_type for i in deflated.values()} == {zipfile.ZIP_DEFLATED}
    # the noise deflated anyway: a few percent smaller, which is why it is stored by default
    assert 0.9 * stored["pose.npy"].file_size < deflated["pose.npy"].compress_size < stored["pose.npy"].file_size
