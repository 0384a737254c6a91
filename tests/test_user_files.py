"""Property tests of the reader of users' own files (``labels.csv``): whatever the bytes, a list of
labels or one clear ``InputError``, never another exception; what a spreadsheet writes comes back."""

from __future__ import annotations

import csv
import io

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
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
