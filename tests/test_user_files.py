"""Property tests of the reader of users' own files (``labels.csv``): whatever the bytes, a list of
labels or one clear ``InputError``, never another exception; what a spreadsheet writes comes back."""

from __future__ import annotations

import csv
import io

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hdloc.errors import InputError  # noqa: E402
from hdloc.studies.tours import read_labels_csv  # noqa: E402

TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _csv(rows, bom: bool) -> bytes:
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(["frame", "label"])
    w.writerows(rows)
    return (b"\xef\xbb\xbf" if bom else b"") + buf.getvalue().encode("utf-8")


@FAST
@given(
    labels=st.lists(TEXT.filter(lambda s: s.strip()), min_size=1, max_size=8), by_name=st.booleans(), bom=st.booleans()
)
def test_what_a_spreadsheet_writes_comes_back(tmp_path, labels, by_name, bom):
    names = [f"img{k:03d}.png" for k in range(len(labels))]
    keys = names if by_name else [str(k) for k in range(len(labels))]
    p = tmp_path / "labels.csv"
    p.write_bytes(_csv(list(zip(keys, labels)), bom))
    assert read_labels_csv(p, names, len(labels)) == [s.strip() for s in labels]


@FAST
@given(data=st.binary(max_size=200), n=st.integers(0, 5))
def test_any_bytes_give_labels_or_one_clear_error(tmp_path, data, n):
    p = tmp_path / "labels.csv"
    p.write_bytes(data)
    try:
        out = read_labels_csv(p, [f"{k}.png" for k in range(n)], n)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc).strip()
    else:
        assert len(out) == n and all(isinstance(v, str) and v for v in out)


@FAST
@given(rows=st.lists(st.tuples(TEXT, TEXT), max_size=6), n=st.integers(0, 4))
def test_any_rows_give_labels_or_one_clear_error(tmp_path, rows, n):
    p = tmp_path / "labels.csv"
    p.write_bytes(_csv(rows, False))
    try:
        out = read_labels_csv(p, [f"{k}.png" for k in range(n)], n)
    except InputError:
        pass
    else:
        assert len(out) == n


NAME = st.text(
    st.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="/\x00"), min_size=1, max_size=10
).filter(lambda s: s.strip(". ") == s and s not in (".", ".."))


@FAST
@given(stems=st.sets(NAME, min_size=1, max_size=5))
@example(stems={"¹0", "2", "10", "a٣"})  # found by hypothesis in CI: "¹" is a digit to str.isdigit, not to int()
def test_a_folder_of_images_with_any_names_reads_every_frame(tmp_path_factory, stems):
    """Image folders of users' own footage: any file names (digits, spaces, accents, emoji) give every
    frame, RGB uint8, once each, in an order that sorts numbers by value."""
    import cv2
    import numpy as np

    from sim_worlds import read_tour

    d = tmp_path_factory.mktemp("folder")
    for k, stem in enumerate(sorted(stems)):
        ok, buf = cv2.imencode(".png", np.full((4, 6, 3), k * 40, np.uint8))
        (d / f"{stem}.png").write_bytes(buf.tobytes())
    tour = read_tour(d)
    frames = list(tour.frames())
    assert len(frames) == len(stems) and all(f.shape == (4, 6, 3) and f.dtype == np.uint8 for f in frames)
    assert sorted(int(f[0, 0, 0]) for f in frames) == [k * 40 for k in range(len(stems))]


# ------------------------------------------------------------------ frames of any shape and type
from hypothesis.extra import numpy as hnp  # noqa: E402

import hdloc  # noqa: E402
from hdloc.errors import HdlocError  # noqa: E402

DTYPES = st.sampled_from(["uint8", "uint16", "float32", "float64", "int64", "bool"])
ANY_ARRAY = DTYPES.flatmap(lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=0, max_dims=4, max_side=40)))


@pytest.fixture(scope="module")
def places():
    rng = __import__("numpy").random.default_rng(0)
    frames = [rng.integers(0, 256, (32, 40, 3), dtype="uint8") for _ in range(6)]
    return hdloc.PlaceRecognizer().fit(frames, [0, 0, 0, 1, 1, 1])


@FAST
@given(x=ANY_ARRAY)
def test_any_array_as_a_frame_gets_an_answer_or_one_clear_error(places, x):
    """A user's array of any dtype and shape: the place recogniser answers it (an RGB uint8 frame of the
    remembered size) or refuses it with one of hdloc's errors, never another exception."""
    ok = x.dtype == "uint8" and x.shape == (32, 40, 3)
    try:
        m = places.match([x])[0]
    except HdlocError as e:
        assert not ok, f"a valid frame was refused: {e}"
        assert str(e) and "\n" not in str(e)
    else:
        assert ok and m.label in (0, 1)


@FAST
@given(frame=hnp.arrays("uint8", st.tuples(st.integers(15, 48), st.integers(15, 64), st.just(3))))
def test_the_patch_histograms_of_any_frame_are_unit_rows(frame):
    """Any RGB frame at least one patch big: every patch histogram is non-negative, of unit length, with
    its bins inside the 10,000 and sorted (the CSR rows the kernels assume)."""
    import numpy as np

    f = hdloc.features.FeatureExtractor(hdloc.FeatureConfig()).extract(np.ascontiguousarray(frame))
    assert f.n_patches == f.grid_shape[0] * f.grid_shape[1] >= 1
    for p in range(f.n_patches):
        cols = f.indices[f.indptr[p] : f.indptr[p + 1]]
        vals = f.values[f.indptr[p] : f.indptr[p + 1]]
        assert cols.size and np.all(np.diff(cols) > 0) and cols.min() >= 0 and cols.max() < f.n_features
        assert np.all(vals >= 0) and abs(float(np.sqrt((vals.astype(np.float64) ** 2).sum())) - 1) < 1e-5
