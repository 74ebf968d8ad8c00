"""Maps (paper Sect. 3.1 and 7): parsers, writers, downsampling, mission space, generators.

Hand-placed cases first (tiny hand-written maps of every format, non-square so that a row/col
mix-up fails), then the real maps of ``../shared/maps`` against their MANIFEST, then property
loops over generated maps.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from conftest import have_shared_maps, read_manifest
from gatherzoo.grid import mapgen
from gatherzoo.grid.maps import (
    MAPS_DIR,
    GridMap,
    MapFormatError,
    from_ascii,
    load_map,
    mission_space,
    resolve_map_path,
    save_map,
)
from gatherzoo.scenario.config import list_scenarios, load_scenario

# 3 rows x 5 cols; free cells (0,0) (0,1) (0,4) (1,1) (1,2) (1,3) (1,4) (2,0) (2,4).
ASCII = """
..##.
#....
.###.
"""
EXPECTED = np.array(
    [
        [1, 1, 0, 0, 1],
        [0, 1, 1, 1, 1],
        [1, 0, 0, 0, 1],
    ],
    dtype=bool,
)


def write_pgm(path: Path, pixels: np.ndarray) -> None:
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode="L").save(path, format="PPM")


# --------------------------------------------------------------------------- parsers


def test_ascii_non_square_rows_and_cols():
    g = from_ascii(ASCII, name="hand")
    assert g.shape == (3, 5) and (g.rows, g.cols) == (3, 5)
    np.testing.assert_array_equal(g.free, EXPECTED)
    assert g.free[0, 4] and not g.free[0, 3] and g.free[2, 0] and not g.free[1, 0]
    assert g.free_cells == 9 and g.name == "hand"
    assert g.to_ascii().split() == ["..##.", "#....", ".###."]


def test_ascii_accepts_movingai_letters_indentation_and_crlf():
    g = from_ascii("  .GS\r\n  @TO\r\n\r\n  W.#\r\n")
    np.testing.assert_array_equal(g.free, [[1, 1, 1], [0, 0, 0], [0, 1, 0]])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty ASCII map"),
        ("...\n..\n", "row 1 has 2 characters, expected 3"),
        ("..x\n...\n", r"row 0 has characters \['x'\]"),
    ],
)
def test_ascii_errors(text, match):
    with pytest.raises(MapFormatError, match=match):
        from_ascii(text)


def test_movingai_non_square(tmp_path):
    p = tmp_path / "hand.map"
    p.write_text("type octile\nheight 3\nwidth 5\nmap\n..@@.\nT....\n.OOO.\n")
    g = load_map(p)
    np.testing.assert_array_equal(g.free, EXPECTED)
    assert g.name == "hand" and g.source == p and g.resolution is None


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("type octile\nheight 3\nwidth 5\n", "without a 'map' line"),
        ("type octile\nwidth 5\nmap\n.....\n", "integer height and width"),
        ("type octile\nheight x\nwidth 5\nmap\n.....\n", "integer height and width"),
        ("type hex\nheight 1\nwidth 5\nmap\n.....\n", "type 'hex', expected 'octile'"),
        ("type octile\nheight 2\nwidth 5\nmap\n.....\n", "header says 2 rows, the map has 1"),
        ("type octile\nheight 1\nwidth 5\nmap\n....\n", "row 0 has 4 characters"),
        ("type octile\nheight 1\nwidth 3\nmap\n.....\n", "row 0 has 5 characters"),
        ("type octile extra\nheight 1\nwidth 5\nmap\n.....\n", "bad MovingAI header line 1"),
    ],
)
def test_movingai_errors_name_the_file(tmp_path, body, match):
    p = tmp_path / "bad.map"
    p.write_text(body)
    with pytest.raises(MapFormatError, match=match) as info:
        load_map(p)
    assert str(p) in str(info.value)


def test_binary_text_map_names_the_file(tmp_path):
    p = tmp_path / "binary.map"
    p.write_bytes(b"type octile\nheight 1\nwidth 2\nmap\n\xff\xfe\n")
    with pytest.raises(MapFormatError, match="not a text map file") as info:
        load_map(p)
    assert str(p) in str(info.value)


def test_ros_yaml_pgm_thresholds_unknown_and_relative_image(tmp_path):
    # p = (255 - pixel) / 255 with free_thresh 0.2, occupied_thresh 0.6:
    # 255 -> p 0 free; 210 -> p 0.176 free; 200 -> p 0.216 unknown; 100 -> p 0.61 occupied;
    # 205 (ROS "unknown" grey) -> p 0.196 free under 0.2 but unknown under 0.19.
    pix = np.array([[255, 210, 200, 100, 0], [0, 255, 205, 255, 0], [255, 0, 0, 0, 255]])
    (tmp_path / "img").mkdir()
    write_pgm(tmp_path / "img" / "hand.pgm", pix)
    y = tmp_path / "hand.yaml"
    y.write_text(
        "image: img/hand.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0  # comentário"
        "\noccupied_thresh: 0.6\nfree_thresh: 0.2",  # no trailing newline, like real files
        encoding="utf-8",
    )
    g = load_map(y)
    assert g.shape == (3, 5) and g.resolution == 0.05 and g.name == "hand"
    np.testing.assert_array_equal(g.free, [[1, 1, 0, 0, 0], [0, 1, 1, 1, 0], [1, 0, 0, 0, 1]])
    y.write_text("image: img/hand.pgm\nresolution: 0.05\nnegate: 0\nfree_thresh: 0.19\n")
    assert not load_map(y).free[1, 2]  # 205 is unknown: not traversable


def test_ros_negate_flips_the_rule(tmp_path):
    pix = np.array([[0, 255, 0], [255, 0, 128]])
    write_pgm(tmp_path / "n.pgm", pix)
    y = tmp_path / "n.yaml"
    y.write_text(
        "image: n.pgm\nresolution: 0.1\nnegate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    # negate 1: p = pixel / 255, so black is free.
    np.testing.assert_array_equal(load_map(y).free, [[1, 0, 1], [0, 1, 0]])


def test_ros_latin1_comment_is_tolerated(tmp_path):
    write_pgm(tmp_path / "l.pgm", np.full((2, 3), 255))
    y = tmp_path / "l.yaml"
    y.write_bytes(b"image: l.pgm\nresolution: 0.1\nnegate: 0 # se negate=1 -> preto\xe9\n")
    assert load_map(y).free.all()


@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        ("resolution: 0.1\n", "needs an 'image' field"),
        ("image: missing.pgm\n", "image file .*missing.pgm not found"),
        ("image: ok.pgm\nnegate: maybe\n", "must be numbers"),
        ("image: ok.pgm\nnegate: 2\n", r"negate = 2: expected one of \[0, 1\]"),
        ("image: ok.pgm\nfree_thresh: 0.7\noccupied_thresh: 0.6\n", "free_thresh"),
        ("image: ok.pgm\nresolution: -1\n", r"resolution \(m/cell\) = -1.0: expected a finite"),
        ("image: ok.pgm\nmode: raw\n", "mode 'raw': expected one of"),
        ("image: [unclosed\n", "invalid YAML"),
        ("image: bad.pgm\n", "cannot read image"),
    ],
)
def test_ros_errors_name_the_file(tmp_path, yaml_text, match):
    write_pgm(tmp_path / "ok.pgm", np.full((2, 2), 255))
    (tmp_path / "bad.pgm").write_bytes(b"not an image")
    y = tmp_path / "m.yaml"
    y.write_text(yaml_text)
    with pytest.raises(MapFormatError, match=match) as info:
        load_map(y)
    assert str(y) in str(info.value)


def test_png_threshold(tmp_path):
    pix = np.array([[255, 127, 128], [0, 200, 255]])
    Image.fromarray(pix.astype(np.uint8)).save(tmp_path / "t.png")
    np.testing.assert_array_equal(load_map(tmp_path / "t.png").free, [[1, 0, 1], [0, 1, 1]])
    np.testing.assert_array_equal(
        load_map(tmp_path / "t.png", threshold=201).free, [[1, 0, 0], [0, 0, 1]]
    )
    with pytest.raises(ValueError, match=r"threshold 300: expected an integer in \[0, 256\]"):
        load_map(tmp_path / "t.png", threshold=300)


def test_txt_file_and_load_errors(tmp_path):
    p = tmp_path / "hand.txt"
    p.write_text(ASCII)
    g = load_map(p)
    np.testing.assert_array_equal(g.free, EXPECTED)
    assert g.source == p and g.name == "hand"
    with pytest.raises(FileNotFoundError, match=r"nowhere\.map"):
        load_map(tmp_path / "nowhere.map")
    (tmp_path / "m.xyz").write_text("...")
    with pytest.raises(MapFormatError, match=r"unknown map suffix '\.xyz'"):
        load_map(tmp_path / "m.xyz")
    (tmp_path / "ragged.txt").write_text("...\n..\n")
    with pytest.raises(MapFormatError, match=r"ragged\.txt"):
        load_map(tmp_path / "ragged.txt")


@pytest.mark.parametrize("suffix", [".map", ".png", ".pgm", ".txt"])
def test_writers_round_trip_non_square(tmp_path, suffix):
    g = GridMap(EXPECTED, name="hand")
    p = save_map(g, tmp_path / "sub" / f"hand{suffix}")
    back = load_map(p)
    assert back == g and back.shape == (3, 5)
    assert not (tmp_path / "sub" / f"hand{suffix}.tmp").exists()


def test_writer_rejects_unknown_suffix(tmp_path):
    with pytest.raises(MapFormatError, match=r"cannot write suffix '\.yaml'"):
        save_map(GridMap(EXPECTED), tmp_path / "x.yaml")


def test_resolve_map_path(tmp_path, monkeypatch):
    assert resolve_map_path("tiny") == (MAPS_DIR / "tiny.map").resolve()
    (tmp_path / "here.map").write_text("type octile\nheight 1\nwidth 2\nmap\n..\n")
    assert resolve_map_path("here.map", base=tmp_path) == (tmp_path / "here.map").resolve()
    monkeypatch.chdir(tmp_path)
    assert resolve_map_path("here.map") == (tmp_path / "here.map").resolve()
    with pytest.raises(FileNotFoundError, match="'no-such-map' not found"):
        resolve_map_path("no-such-map")


# --------------------------------------------------------------------------- GridMap


def test_gridmap_is_frozen_and_copies_its_input():
    arr = EXPECTED.copy()
    g = GridMap(arr)
    arr[0, 0] = False
    assert g.free[0, 0]  # a copy was taken
    with pytest.raises(ValueError):
        g.free[0, 0] = False  # read-only
    with pytest.raises(AttributeError):
        g.name = "other"  # type: ignore[misc]
    assert g == GridMap(EXPECTED, name="other") and hash(g) == hash(GridMap(EXPECTED))
    assert g != GridMap(EXPECTED.T)
    assert g.is_free((0, 4)) and not g.is_free((0, 3)) and not g.is_free((3, 0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"free": np.ones(5, bool)}, "expected a non-empty 2-D array"),
        ({"free": np.ones((0, 3), bool)}, "expected a non-empty 2-D array"),
        ({"free": np.ones((2, 2), bool), "resolution": 0.0}, "GridMap.resolution"),
    ],
)
def test_gridmap_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GridMap(**kwargs)


# --------------------------------------------------------------------------- downsample


def test_downsample_rule_strict_majority_and_edge_blocks():
    # 5 x 7, factor 2 -> 3 x 4; edge blocks count their missing cells as blocked.
    free = np.zeros((5, 7), dtype=bool)
    free[0:2, 0:2] = True  # 4/4 -> free
    free[0:2, 2:4] = [[1, 1], [1, 0]]  # 3/4 -> free
    free[0:2, 4:6] = [[1, 1], [0, 0]]  # 2/4 -> blocked (not more than half)
    free[0:2, 6] = True  # 2 of a 2x2 block (col 7 missing) -> blocked
    free[4, 0:2] = True  # 2 of a 2x2 block (row 5 missing) -> blocked
    g = GridMap(free, name="m", resolution=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = g.downsample(2)
    assert c.shape == (3, 4) and c.resolution == pytest.approx(0.1) and c.name == "m/2"
    np.testing.assert_array_equal(c.free, [[1, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    assert g.downsample(1) is g


def test_downsample_warns_when_it_closes_a_passage():
    # Two 8x8 rooms joined by a 1-cell-wide door: at factor 2 the door's blocks are 1/4 free.
    free = np.zeros((8, 18), dtype=bool)
    free[0:8, 0:8] = True
    free[0:8, 10:18] = True
    free[3, 8:10] = True  # a 1-cell-wide, 2-cell-long door at rows 3, cols 8-9
    g = GridMap(free, name="two-rooms")
    with pytest.warns(UserWarning, match="splits its largest free region into 2 pieces"):
        c = g.downsample(2)
    assert ndimage.label(c.free)[1] == 2
    wide = free.copy()
    wide[2:6, 8:10] = True  # a 4-cell-wide door survives
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = GridMap(wide).downsample(2)
    assert ndimage.label(c.free)[1] == 1


@pytest.mark.parametrize("factor", [0, -2, 1.5, True, "2"])
def test_downsample_bad_factor(factor):
    with pytest.raises(ValueError, match=r"downsample factor .*: expected an integer >= 1"):
        GridMap(EXPECTED).downsample(factor)


# --------------------------------------------------------------------------- mission space


def test_mission_space_is_the_4_connected_region_of_the_oc():
    g = from_ascii(
        """
        ...#....
        ...#....
        ####.#..
        ..##.#..
        """
    )
    # A: rows 0-1, cols 0-2 (6 cells). B: cols 4-7 of rows 0-1, (2,4), (3,4), cols 6-7 of
    # rows 2-3 (14 cells). C: row 3, cols 0-1 (2 cells).
    assert g.free_cells == 22
    mask, dropped = mission_space(g.free, (0, 0))
    assert mask.sum() == 6 and dropped == 16 and mask[1, 2] and not mask[3, 0]
    mask, dropped = mission_space(g, (3, 4))
    assert mask.sum() == 14 and dropped == 8 and mask[0, 7] and mask[3, 7] and not mask[0, 0]
    mask, dropped = mission_space(g.free)  # no OC: the largest region
    assert mask.sum() == 14 and dropped == 8


def test_mission_space_diagonal_contact_does_not_connect():
    g = from_ascii(
        """
        ..#
        ..#
        ##.
        """
    )
    mask, dropped = mission_space(g.free, (0, 0))
    assert mask.sum() == 4 and not mask[2, 2] and dropped == 1


@pytest.mark.parametrize(
    ("oc", "match"),
    [((3, 0), r"oc \(3, 0\) is outside the 3x5 grid"), ((0, 2), r"oc \(0, 2\) is on an obstacle")],
)
def test_mission_space_errors_name_the_cell(oc, match):
    with pytest.raises(ValueError, match=match):
        mission_space(EXPECTED, oc)


def test_mission_space_of_an_empty_map():
    with pytest.raises(ValueError, match="no free cell"):
        mission_space(np.zeros((2, 3), bool))


# --------------------------------------------------------------------------- project maps

PROJECT_MAPS = sorted(p.stem for p in MAPS_DIR.glob("*.map"))
STATED_SIZES = {
    "paper-a": (220, 300),
    "paper-d": (250, 350),
}  # the sizes aimed at: about 300x220, 350x250


def test_project_maps_exist():
    assert {"paper-a", "paper-d", "tiny", "small-rooms", "small-halls"} <= set(PROJECT_MAPS)


@pytest.mark.parametrize("name", PROJECT_MAPS)
def test_project_map_loads_with_its_stated_size(name):
    path = MAPS_DIR / f"{name}.map"
    head = dict(line.split() for line in path.read_text().splitlines()[:3])
    g = load_map(path)
    assert g.shape == (int(head["height"]), int(head["width"]))
    if name in STATED_SIZES:
        assert g.shape == STATED_SIZES[name]
    else:
        assert g.rows <= 40 and g.cols <= 40
    assert ndimage.label(g.free)[1] == 1  # one 4-connected free region, nothing dropped


@pytest.mark.parametrize("name", list_scenarios())
def test_scenario_oc_is_free_and_reaches_the_whole_map(name):
    s = load_scenario(name)
    mask, dropped = s.mission
    assert s.grid.free[s.oc] and mask[s.oc] and dropped == 0


# --------------------------------------------------------------------------- real maps

REAL = sorted(read_manifest()) if have_shared_maps() else ["(absent)"]


def test_manifest_lists_every_real_map(shared_maps, manifest):
    on_disk = {p.stem for p in shared_maps.glob("*.yaml")}
    assert on_disk == set(manifest) and len(on_disk) == 9


@pytest.mark.parametrize("name", REAL)
def test_real_map_matches_its_manifest(shared_maps, manifest, name):
    row = manifest[name]
    g = load_map(shared_maps / f"{name}.yaml")
    assert (g.cols, g.rows) == (row.width, row.height)
    assert g.resolution == pytest.approx(row.resolution)
    assert g.free_cells == row.free
    mask, dropped = mission_space(g.free)
    assert mask.sum() == row.largest and dropped == row.free - row.largest


def test_cumberland_building_is_the_mission_space(shared_maps, manifest):
    g = load_map(shared_maps / "cumberland.yaml")
    mask, dropped = mission_space(g.free, (300, 500))
    assert mask.sum() == manifest["cumberland"].largest == 171_703
    assert dropped == g.free_cells - 171_703
    # The outside of the building touches the image border; the building does not.
    assert not (mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())
    border = np.argwhere(g.free & ~mask)
    outside, _ = mission_space(g.free, tuple(border[0]))
    assert outside.sum() > 100_000 and not (outside & mask).any()


# --------------------------------------------------------------------------- generators

SHAPES = [(40, 40), (36, 52), (90, 64)]


@pytest.mark.parametrize("kind", ["rooms", "halls"])
@pytest.mark.parametrize("shape", SHAPES)
def test_generator_same_seed_same_map_other_seed_other_map(kind, shape):
    a = mapgen.generate(kind, *shape, seed=7)
    b = mapgen.generate(kind, *shape, seed=7)
    c = mapgen.generate(kind, *shape, seed=8)
    assert a == b and a.free.tobytes() == b.free.tobytes()
    assert a != c


@pytest.mark.parametrize("kind", ["rooms", "halls"])
def test_generated_maps_are_one_region_with_a_border(kind):
    for seed in range(12):
        for shape in SHAPES:
            g = mapgen.generate(kind, *shape, seed=seed)
            assert g.shape == shape
            _, n = ndimage.label(g.free)
            assert n == 1, (kind, seed, shape)
            assert not (g.free[0].any() or g.free[-1].any() or g.free[:, 0].any())
            assert not g.free[:, -1].any()
            assert 0.2 < g.free.mean() < 0.95, (kind, seed, shape, g.free.mean())


def test_rooms_are_homogeneous_and_halls_open_areas_joined_by_corridors():
    r = mapgen.rooms(120, 160, seed=1, min_room=12)
    # Rooms stop splitting below 2 * min_room + wall across: no free cell is far from a wall.
    assert ndimage.distance_transform_edt(r.free).max() <= 13
    assert ndimage.label(r.free)[1] == 1
    h = mapgen.halls(120, 160, seed=1, corridor=2, n_halls=6)
    assert ndimage.distance_transform_edt(h.free).max() >= 10  # large open areas
    # Peeling two cells off every wall removes the 2-wide corridors and separates the halls.
    assert ndimage.label(ndimage.binary_erosion(h.free, iterations=2))[1] >= 2


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: mapgen.generate("caves", 40, 40), "map kind 'caves'"),
        (lambda: mapgen.rooms(10, 40), "map size 10x40"),
        (lambda: mapgen.halls(40, 8), "map size 40x8"),
        (lambda: mapgen.rooms(40, 40, wall=0), "wall 0: expected a finite number >= 1"),
        (lambda: mapgen.rooms(40, 40, door=20), "door: expected at most min_room"),
        (lambda: mapgen.halls(40, 40, corridor=0), "corridor 0: expected a finite number >= 1"),
        (lambda: mapgen.rooms(40.0, 40), "rows 40.0: expected an integer"),
    ],
)
def test_generator_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("name", sorted(mapgen.PROJECT_MAPS))
def test_project_maps_are_the_generator_output(name: str) -> None:
    on_disk = load_map(MAPS_DIR / f"{name}.map")
    assert np.array_equal(mapgen.project_map(name).free, on_disk.free)


def test_mapgen_writes_into_the_checkouts_maps_by_default(tmp_path, monkeypatch, capsys):
    from gatherzoo.utils import project_files

    monkeypatch.setattr(mapgen, "PROJECT_MAPS", {"tiny": mapgen.PROJECT_MAPS["tiny"]})
    (tmp_path / "maps").mkdir()
    monkeypatch.setattr(project_files, "checkout_root", lambda: tmp_path)
    assert mapgen.main([]) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / "maps" / "tiny.map")]
    assert (tmp_path / "maps" / "tiny.map").read_bytes() == (MAPS_DIR / "tiny.map").read_bytes()
    assert mapgen.main([str(tmp_path / "elsewhere")]) == 0
    assert (tmp_path / "elsewhere" / "tiny.map").read_bytes() == (
        MAPS_DIR / "tiny.map"
    ).read_bytes()
    monkeypatch.setattr(project_files, "checkout_root", lambda: None)
    assert mapgen.main([]) == 2
    assert "not run from a source checkout: give an output folder" in capsys.readouterr().err
    assert mapgen.main(["--out", "x"]) == 2
    assert "usage: python -m gatherzoo.grid.mapgen [-h] [OUT_DIR]" in capsys.readouterr().err
    assert mapgen.main(["--help"]) == 0
    assert "OUT_DIR" in capsys.readouterr().out
