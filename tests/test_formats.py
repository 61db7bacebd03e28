"""Map formats: reading each one, writing text and Moving AI back, and clear errors on bad files."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from planbench import MapFormatError, read_map
from planbench.formats import format_for
from tests.conftest import shared_map


def test_text_matrix_reads_iqaco(reg):
    g = read_map(shared_map("iqaco/map_base_20.txt"), reg.formats)
    assert (g.width, g.height) == (20, 20)
    assert g.obstacle_ratio == pytest.approx(0.24)
    assert g.occupied[1, 2] and not g.occupied[0, 0]


def test_text_separated_and_roundtrip(reg, tmp_path):
    f = tmp_path / "m.txt"
    f.write_text("0 1 0\n1, 0, 0\n\n0 0 1\n")
    g = read_map(f, reg.formats)
    assert g.occupied.tolist() == [[False, True, False], [True, False, False], [False, False, True]]
    out = tmp_path / "out.txt"
    reg.formats["text"].write(g, out)
    assert np.array_equal(read_map(out, reg.formats).occupied, g.occupied)


def test_movingai_map_and_scen(reg):
    g = read_map(shared_map("movingai/random-32-32-20.map"), reg.formats)
    assert (g.width, g.height) == (32, 32) and g.diagonal == "no-cut"
    assert g.occupied[0, 10] and not g.occupied[0, 0]
    scen = shared_map("movingai/random-32-32-20-random-1.scen")
    lines = format_for(scen, reg.formats).scenarios(scen)
    assert lines[0].start == (5, 16) and lines[0].goal == (31, 24)
    assert lines[0].optimum == pytest.approx(31.3137085) and lines[0].bucket == 7


def test_movingai_roundtrip_and_terrain(reg, tmp_path):
    f = tmp_path / "t.map"
    f.write_text("type octile\nheight 2\nwidth 4\nmap\n.GS@\nOTW.\n")
    g = read_map(f, reg.formats)
    assert g.occupied.tolist() == [[False, False, False, True], [True, True, True, False]]
    out = tmp_path / "o.map"
    reg.formats["movingai"].write(g, out)
    assert np.array_equal(read_map(out, reg.formats).occupied, g.occupied)


def test_image_map(reg, tmp_path):
    arr = np.full((4, 6), 255, np.uint8)
    arr[1, 2] = 0
    arr[3, 5] = 100
    for suffix in (".png", ".pgm"):
        f = tmp_path / f"m{suffix}"
        Image.fromarray(arr).save(f)
        g = read_map(f, reg.formats)
        assert g.occupied.sum() == 2 and g.occupied[1, 2] and g.occupied[3, 5]


def test_ros_map_yaml(reg, tmp_path):
    arr = np.full((3, 4), 254, np.uint8)
    arr[0, 0] = 0       # occupied
    arr[2, 3] = 205     # unknown (p = 0.196...) -> blocked
    arr[1, 1] = 240     # free-ish
    Image.fromarray(arr).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    g = read_map(tmp_path / "m.yaml", reg.formats)
    assert g.resolution == 0.05 and g.origin == (-1.0, 2.0)
    assert g.occupied.sum() == 2 and g.occupied[0, 0] and g.occupied[2, 3]
    (tmp_path / "n.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 1\n")
    assert read_map(tmp_path / "n.yaml", reg.formats).occupied.sum() == 11


@pytest.mark.parametrize(
    "name, text, needle",
    [
        ("empty.txt", "", "empty"),
        ("ragged.txt", "000\n00\n", "ragged"),
        ("chars.txt", "010\n0x0\n", "unknown cell 'x'"),
        ("size.map", "type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "declares height 3"),
        ("width.map", "type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "declares width 3"),
        ("terrain.map", "type octile\nheight 1\nwidth 2\nmap\n.?\n", "unknown terrain"),
        ("bad.yaml", "image: nothere.pgm\nresolution: 1\norigin: [0,0,0]\n", "not found"),
        ("bad.yml", "resolution: 1\n", "missing key 'image'"),
        ("m.xyz", "0\n", "no map format"),
    ],
)
def test_bad_files_say_what_is_wrong(reg, tmp_path, name, text, needle):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(MapFormatError, match=needle.replace("(", r"\(")):
        read_map(f, reg.formats)
