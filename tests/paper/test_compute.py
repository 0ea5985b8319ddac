"""The paper's data saved and reloaded: a damaged file is named, not a traceback."""

import numpy as np
import pytest

from flatarm.base.errors import FlatarmError


def test_damaged_paper_data_is_named(tmp_path):
    """A changed NetCDF file or a cut measured.json under OUT/data raised from deep inside h5py or json."""
    import h5py
    import xarray as xr

    from flatarm.analysis.study import write_dataset
    from flatarm.base.errors import ResultFileError
    from flatarm.base.io import write_json
    from flatarm.paper.compute import DATA_FORMAT, load_paper_data

    data = tmp_path / "data"
    write_json(data / "tables.json", {"format": DATA_FORMAT, "damping_model": "exact"})
    path = write_dataset(xr.Dataset({"torque_cost": (("tf",), np.array([1.0, 2.0]))}, coords={"tf": [0.5, 0.6]}),
                         data / "stiffness.nc")
    with h5py.File(path, "r") as f:
        offset = f["torque_cost"].id.get_offset()
    damaged = bytearray(path.read_bytes())
    damaged[offset:offset + 8] = np.float64(5.0).tobytes()  # torque_cost[0] = 5 instead of 1: a valid file still
    path.write_bytes(bytes(damaged))
    with pytest.raises(ResultFileError, match=rf"^{path} is damaged or not a flatarm result .* move it away"):
        load_paper_data(tmp_path)
    assert path.read_bytes() == bytes(damaged)
    (data / "measured.json").write_text('{"runs": [1, 2')
    with pytest.raises(FlatarmError, match=rf"^{data / 'measured.json'} is damaged \(.*\); it was left untouched"):
        load_paper_data(tmp_path)
