"""Atomic writes: files get the permissions a plain open() would give; NetCDF results carry their checksum."""

import os
import stat

import numpy as np
import pytest

from flatarm.analysis.study import write_dataset
from flatarm.base.io import write_csv, write_json, write_text


@pytest.fixture
def umask():
    """Set the process umask for a test and restore it afterwards."""
    old = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _small_dataset():
    import xarray as xr

    return xr.Dataset({"area": (("tf",), np.array([0.1, np.nan, 0.3])),
                       "status": (("tf",), np.array([1, 0, 2], dtype=np.int8)),
                       "message": (("tf",), np.array(["", "", "FlatarmError: x"], dtype=object))},
                      coords={"tf": [0.4, 0.5, 0.6]})


def _writers(tmp_path):
    return {"text": lambda p: write_text(p, "x\n"), "json": lambda p: write_json(p, {"a": 1}),
            "csv": lambda p: write_csv(p, ["t [s]"], np.zeros((2, 1))),
            "netcdf": lambda p: write_dataset(_small_dataset(), p)}


@pytest.mark.parametrize("kind", ["text", "json", "csv", "netcdf"])
def test_a_new_file_gets_0666_less_the_umask(tmp_path, umask, kind):
    """mkstemp's 0600 leaked into every result: under umask 022 a plain open() gives 0644."""
    write = _writers(tmp_path)[kind]
    umask(0o022)
    write(tmp_path / "a")
    assert _mode(tmp_path / "a") == 0o644
    umask(0o027)
    write(tmp_path / "b")
    assert _mode(tmp_path / "b") == 0o640


def test_a_replaced_file_keeps_its_permissions(tmp_path, umask):
    path = tmp_path / "kept.txt"
    write_text(path, "first\n")
    os.chmod(path, 0o604)
    write_text(path, "second\n")
    assert path.read_text() == "second\n" and _mode(path) == 0o604


def test_a_netcdf_file_reads_back_with_its_checksum_verified(tmp_path):
    from flatarm.base.io import CHECKSUM_ATTR, content_checksum, read_netcdf, write_netcdf

    ds = _small_dataset()
    path = write_netcdf(ds, tmp_path / "r.nc")
    back = read_netcdf(path)
    assert CHECKSUM_ATTR not in back.attrs and CHECKSUM_ATTR not in ds.attrs  # checked, dropped; the caller's kept
    assert content_checksum(back) == content_checksum(ds)
    np.testing.assert_array_equal(back["area"].values, ds["area"].values)
    changed = ds.copy(deep=True)
    changed["message"].values[2] = "FlatarmError: y"
    assert content_checksum(changed) != content_checksum(ds)


def test_a_netcdf_file_changed_on_disk_is_damaged_and_named(tmp_path):
    import h5py

    from flatarm.base.errors import ResultFileError
    from flatarm.base.io import read_netcdf, write_netcdf

    path = write_netcdf(_small_dataset(), tmp_path / "r.nc")
    with h5py.File(path, "r") as f:
        offset = f["area"].id.get_offset()  # the raw values: HDF5 has no checksum there
    data = bytearray(path.read_bytes())
    data[offset:offset + 8] = np.float64(0.2).tobytes()  # area[0] = 0.2 instead of 0.1: still a valid file
    path.write_bytes(bytes(data))
    with pytest.raises(ResultFileError, match=rf"^{path} is damaged or not a flatarm result \(its contents do not "
                                              r"match their checksum\); it was left untouched: move it away"):
        read_netcdf(path)
    assert path.read_bytes() == bytes(data)


def test_keep_suffix_gives_the_temporary_file_the_targets_suffix(tmp_path):
    """matplotlib's animation writers choose the format by the file name: a temporary ``.tmp`` name is refused."""
    from flatarm.base.io import atomic_path

    target = tmp_path / "arm.gif"
    with atomic_path(target, keep_suffix=True) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".arm.gif.") and tmp.name.endswith(".tmp.gif")
        tmp.write_bytes(b"GIF89a")
        assert not target.exists()  # nothing at the target until the write is done
    assert target.read_bytes() == b"GIF89a" and list(tmp_path.iterdir()) == [target]
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".tmp"  # the default is unchanged
