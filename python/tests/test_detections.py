"""read_detections and Detections: the values of the file, numpy views, and
the reader's validation with the reader's words."""

import h5py
import numpy as np
import pytest

import calib

FIELDS_1D = ["sample", "label", "logit", "matched", "center_dist", "ego_dist", "density"]
FIELDS_BOX = ["mean", "var", "gt"]


def h5_arrays(path):
    with h5py.File(path, "r") as f:
        g = f["detections"]
        return {k: g[k][()] for k in g}, [n.decode() if isinstance(n, bytes) else n
                                          for n in f.attrs["class_names"]]


def test_read_gives_the_file_values_as_views(golden):
    path = golden / "val_f32.h5"
    det = calib.read_detections(str(path))
    raw, names = h5_arrays(path)
    assert len(det) == 2011 and det.class_names == names and det.path == str(path)
    for name in FIELDS_1D + FIELDS_BOX:
        got = getattr(det, name)
        # float32 in the file, float64 in calib: the same values exactly.
        np.testing.assert_array_equal(got, raw[name].astype(got.dtype))
        assert not got.flags.writeable
        # A view, not a copy: two reads share one buffer.
        assert np.shares_memory(got, getattr(det, name))
    assert det.logit.dtype == np.float64 and det.label.dtype == np.int32
    assert det.sample.dtype == np.int64 and det.matched.dtype == np.uint8
    assert det.mean.shape == (2011, 7) and det.mean.flags.f_contiguous
    assert det.z_dens is None and det.score_calibrated is None
    with pytest.raises(ValueError):
        det.logit[0] = 1.0
    # The SHA-256 of the file's bytes (hashlib, independently).
    import hashlib
    assert det.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def small(**overrides):
    """Five valid rows, two classes, with every optional dataset."""
    rows = dict(
        sample=np.array([0, 0, 1, 2, 2]), label=np.array([0, 1, 1, 0, 1]),
        logit=np.array([-1.0, 0.5, 2.0, 0.0, -3.0], dtype=np.float32),
        matched=np.array([1, 0, 1, 0, 1], dtype=bool),
        center_dist=np.array([0.5, np.nan, 1.5, np.nan, 0.0]),
        ego_dist=np.array([10.0, 20.0, 5.0, 0.0, 7.5]),
        density=np.array([0.0, 0.25, 0.5, 0.75, 1.0]),
        mean=np.arange(35, dtype=float).reshape(5, 7),
        var=np.full((5, 7), 0.5), gt=np.arange(35, dtype=float).reshape(5, 7) + 0.1,
        class_names=["car", "pedestrian"])
    rows.update(overrides)
    return rows


def test_arrays_round_trip_and_are_copied_once():
    rows = small()
    det = calib.Detections(**rows)
    np.testing.assert_array_equal(det.logit, rows["logit"].astype(np.float64))
    np.testing.assert_array_equal(det.matched, [1, 0, 1, 0, 1])
    np.testing.assert_array_equal(det.mean, rows["mean"])
    np.testing.assert_array_equal(det.center_dist, rows["center_dist"])
    # calib keeps its own validated copy: changing the caller's array later changes nothing.
    rows["density"][0] = 5.0
    assert det.density[0] == 0.0


def test_save_writes_a_file_the_reader_and_cli_accept(tmp_path, cli):
    det = calib.Detections(**small(split="calib"))
    det.save(tmp_path / "d.h5")
    back = calib.read_detections(tmp_path / "d.h5")
    for name in FIELDS_1D + FIELDS_BOX:
        np.testing.assert_array_equal(getattr(back, name), getattr(det, name))
    assert back.split == "calib" and back.class_names == ["car", "pedestrian"]
    cli.run("validate", tmp_path / "d.h5")


# One broken rule of DESIGN section 3 each: the argument, its bad value, the row.
BROKEN = [
    ("label", lambda r: r["label"].__setitem__(2, 2), 2),
    ("logit", lambda r: r["logit"].__setitem__(1, np.inf), 1),
    ("matched", lambda r: r.__setitem__("matched", np.array([1, 0, 3, 0, 1], np.uint8)), 2),
    ("center_dist", lambda r: r["center_dist"].__setitem__(4, np.nan), 4),
    ("ego_dist", lambda r: r["ego_dist"].__setitem__(3, -1.0), 3),
    ("density", lambda r: r["density"].__setitem__(4, 1.5), 4),
    ("var", lambda r: r["var"].__setitem__((1, 6), 0.0), 1),
    ("gt", lambda r: r["gt"].__setitem__((2, 3), np.nan), 2),
    ("mean", lambda r: r["mean"].__setitem__((0, 0), np.nan), 0),
]


def write_h5(path, rows):
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "calib.detections"
        f.attrs["schema_version"] = 1
        f.attrs["class_names"] = rows["class_names"]
        g = f.create_group("detections")
        for k, v in rows.items():
            if k != "class_names":
                g[k] = np.asarray(v, dtype=np.uint8) if k == "matched" else v


@pytest.mark.parametrize("dataset,breakit,row", BROKEN, ids=[b[0] for b in BROKEN])
def test_array_validation_says_what_the_reader_says(tmp_path, cli, dataset, breakit, row):
    rows = small()
    rows["logit"] = rows["logit"].astype(np.float64)
    breakit(rows)
    with pytest.raises(ValueError) as from_arrays:
        calib.Detections(**rows)
    path = tmp_path / "bad.h5"
    write_h5(path, rows)
    with pytest.raises(ValueError) as from_file:
        calib.read_detections(path)
    rule = str(from_file.value).split(f"dataset '/detections/{dataset}', row {row}: ", 1)
    assert rule[0] == f"{path}: " and len(rule) == 2, str(from_file.value)
    assert str(from_arrays.value) == f"Detections: argument '{dataset}', row {row}: {rule[1]}"
    # ... and calib validate, exit status 3, the same message as read_detections.
    assert cli.error("validate", path, expect=3) == str(from_file.value)


def test_shapes_dtypes_and_overflowing_integers():
    with pytest.raises(ValueError, match=r"argument 'gt': has 4 rows but logit has 5"):
        calib.Detections(**small(gt=np.zeros((4, 7))))
    with pytest.raises(ValueError, match=r"argument 'var' must have shape \[N, 7\]"):
        calib.Detections(**small(var=np.ones((5, 6))))
    with pytest.raises(ValueError, match=r"argument 'label' must hold integers; got dtype float64"):
        calib.Detections(**small(label=np.array([0.0, 1, 1, 0, 1])))
    # 2**32 would wrap to 0, a valid label, in an int32 cast: refused before.
    with pytest.raises(ValueError, match=r"argument 'label', row 3: label 4294967296 is outside \[0, 2\)"):
        calib.Detections(**small(label=np.array([0, 1, 1, 2**32, 1])))
    with pytest.raises(ValueError, match=r"argument 'matched', row 0: matched is 256; it must be 0 or 1"):
        calib.Detections(**small(matched=np.array([256, 0, 1, 0, 1])))
    with pytest.raises(ValueError, match=r"entries 0 and 1 are both 'car'"):
        calib.Detections(**small(class_names=["car", "car"]))
    with pytest.raises(ValueError, match=r"argument 'class_names' is empty"):
        calib.Detections(**small(class_names=[], label=np.zeros(5, int) - 1))


def test_file_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="cannot open as an HDF5 file"):
        calib.read_detections(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not HDF5")
    with pytest.raises(ValueError, match="cannot open as an HDF5 file"):
        calib.read_detections(tmp_path / "text.h5")
