"""Results save and load back identically; saving is atomic; corrupt results are refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.errors import ParameterError
from workbench.results.outputs import atomic_write_text
from workbench.results.record import Result, to_jsonable


def _result() -> Result:
    return Result.create(
        "demo",
        {"a": np.float64(1.5), "b": (1, 2), "c": {"d": np.int64(3)}, "e": np.array([1.0, 2.0])},
        study_name="paper",
        study_hash="0123456789abcdef",
        arrays={"t": np.linspace(0, 1, 5), "y": np.arange(6.0).reshape(2, 3)},
    )


def test_round_trip_is_identical(tmp_path) -> None:
    r = _result()
    r.save(tmp_path / "out")
    back = Result.load(tmp_path / "out")
    assert back.kind == "demo"
    assert back.data == {"a": 1.5, "b": [1, 2], "c": {"d": 3}, "e": [1.0, 2.0]}
    assert back.meta == r.meta
    assert back.meta["study_hash"] == "0123456789abcdef"
    assert set(back.arrays) == {"t", "y"}
    np.testing.assert_array_equal(back.arrays["y"], r.arrays["y"])
    assert "casadi" in back.meta["versions"] and back.meta["git_commit"]


def test_save_replaces_and_leaves_no_temporaries(tmp_path) -> None:
    _result().save(tmp_path / "out")
    _result().save(tmp_path / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["arrays.npz", "result.json"]


def test_corrupt_result_is_a_parameter_error(tmp_path) -> None:
    _result().save(tmp_path / "out")
    (tmp_path / "out" / "result.json").write_text("{not json")
    with pytest.raises(ParameterError, match="valid saved result"):
        Result.load(tmp_path / "out")
    with pytest.raises(ParameterError):
        Result.load(tmp_path / "missing")


def test_jsonable_handles_non_finite_and_numpy() -> None:
    out = to_jsonable({"x": float("nan"), "y": np.float32(2.0), "z": np.bool_(True)})
    assert out == {"x": None, "y": 2.0, "z": True}
    json.dumps(out, allow_nan=False)


def test_atomic_write_text(tmp_path) -> None:
    path = atomic_write_text(tmp_path / "a" / "f.txt", "hello")
    assert path.read_text() == "hello"
    assert [p.name for p in path.parent.iterdir()] == ["f.txt"]


def test_arrays_are_the_archive_numpy_writes_at_a_lower_level(tmp_path) -> None:
    import zipfile

    from workbench.results.record import write_npz

    rng = np.random.default_rng(0)
    arrays = {
        "t": np.linspace(0.0, 20.0, 4001),
        "theta": rng.standard_normal((4001, 4)),
        "flags": np.array([True, False]),
        "empty": np.zeros((0, 3)),
        "n": np.array(7),
    }
    write_npz(tmp_path / "a.npz", arrays)
    np.savez_compressed(tmp_path / "b.npz", **arrays)
    with np.load(tmp_path / "a.npz", allow_pickle=False) as ours:
        assert sorted(ours.files) == sorted(arrays)
        for name, value in arrays.items():
            assert ours[name].dtype == value.dtype and np.array_equal(ours[name], value)
    with zipfile.ZipFile(tmp_path / "a.npz") as a, zipfile.ZipFile(tmp_path / "b.npz") as b:
        assert [i.filename for i in a.infolist()] == [i.filename for i in b.infolist()]
        assert {i.compress_type for i in a.infolist()} == {zipfile.ZIP_DEFLATED}
        for name in a.namelist():  # the same .npy members, byte for byte, inflated
            assert a.read(name) == b.read(name)


def test_a_verified_load_reads_each_array_when_first_asked_and_the_same_values(tmp_path) -> None:
    """``load_verified`` with the recorded digest: the arrays are a :class:`SavedArrays`, none
    decompressed until read, each equal to the eager load's, in the archive's order."""
    from workbench.results.record import SavedArrays
    from workbench.results.store import digest_folder, load_verified

    r = _result()
    folder = r.save(tmp_path / "out")
    eager = Result.load(folder)
    lazy = load_verified(folder, digest_folder(folder))
    assert isinstance(lazy.arrays, SavedArrays) and isinstance(eager.arrays, dict)
    assert lazy.arrays._read == {}  # nothing decompressed by loading
    assert list(lazy.arrays) == list(eager.arrays) == ["t", "y"] and len(lazy.arrays) == 2
    assert lazy.data == eager.data and lazy.meta == eager.meta
    y = lazy.arrays["y"]
    assert list(lazy.arrays._read) == ["y"] and lazy.arrays["y"] is y  # read once, then kept
    for name in eager.arrays:
        assert np.array_equal(lazy.arrays[name], eager.arrays[name])
        assert lazy.arrays[name].dtype == eager.arrays[name].dtype
    assert "z" not in lazy.arrays and lazy.arrays.get("z") is None
    with pytest.raises(KeyError):
        lazy.arrays["z"]
    # saved again, the lazy result writes the same arrays
    again = Result.load(lazy.save(tmp_path / "again"))
    assert all(np.array_equal(again.arrays[k], eager.arrays[k]) for k in eager.arrays)


def test_a_verified_load_of_an_archive_that_is_not_one_is_corrupt(tmp_path) -> None:
    """A digest recorded over a broken archive still gives no result: the archive's directory
    is read when it is loaded, lazily or not."""
    from workbench.results.store import CorruptResult, digest_folder, load_verified

    folder = _result().save(tmp_path / "out")
    for payload in (b"not an archive", np.lib.format.magic(1, 0) + b"{'descr': '<f8'}"):
        (folder / "arrays.npz").write_bytes(payload)
        with pytest.raises(CorruptResult, match="must hold a valid saved result"):
            load_verified(folder, digest_folder(folder))
        with pytest.raises(CorruptResult):
            load_verified(folder, None)


def test_a_verified_load_loads_the_bytes_it_checked(tmp_path, monkeypatch) -> None:
    """``load_verified`` reads each file once: a file that changes after its digest was checked
    (here: on any later read) cannot slip in, and the result is the one the digest covers."""
    from pathlib import Path

    from workbench.results.store import digest_folder, load_verified

    folder = _result().save(tmp_path / "out")
    digest = digest_folder(folder)
    original = Result.load(folder)
    reads: list[str] = []
    real_bytes, real_text = Path.read_bytes, Path.read_text

    def tampered(path: Path, real: object) -> object:
        payload = real(path)  # type: ignore[operator]
        if path.parent == folder:
            reads.append(path.name)
            if reads.count(path.name) > 1 and path.name == "result.json":
                if isinstance(payload, bytes):
                    return payload.replace(b'"demo"', b'"other"')
                assert isinstance(payload, str)
                return payload.replace('"demo"', '"other"')
        return payload

    monkeypatch.setattr(Path, "read_bytes", lambda p: tampered(p, real_bytes))
    monkeypatch.setattr(Path, "read_text", lambda p, *a, **k: tampered(p, real_text))
    got = load_verified(folder, digest)
    assert sorted(reads) == ["arrays.npz", "result.json"]  # each file read once
    assert got.kind == original.kind == "demo" and got.data == original.data
