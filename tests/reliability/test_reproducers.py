"""The reproducers of issue 12 (../shared/reliability-cases/*/repro.sh) as regression tests.

Each corrupted input is rebuilt here from the shared data, as the case's README line describes it
(the cases' own files stay in /work/shared). Every case must now end in one typed error line that
names the corrupted file; commands run in a subprocess with a time and memory limit, so a crash
or a hang fails the test instead of the test run.
"""

from __future__ import annotations

import gzip
import os
import struct
import sys

import pytest

G = "opensim-gait2392-subject01"
GR = f"{G}/opensim-results"
E = "equinus-gait-moissenet2019"
C = "knee-grand-challenge-GC5-PS"


def _api(tools, folder, call: str):
    """Run ``myoforce.io.<call>`` in a subprocess; returns the CompletedProcess (exit 1 and the
    exception's one line ``myoforce api: error: ... (Class)`` on a failure)."""
    code = ("import sys\nfrom myoforce.cli import error_line\nimport myoforce.io as io\n"
            f"try:\n    io.{call}\nexcept Exception as exc:\n    print(error_line('api', exc), file=sys.stderr)\n"
            "    sys.exit(1)\n")
    return tools.run_limited([sys.executable, "-c", code], folder, timeout=60)


def _replace_last_time(text: str, value: str) -> str:
    lines = text.rstrip("\n").split("\n")
    first, sep, rest = lines[-1].lstrip().partition("\t")
    lines[-1] = value + sep + rest
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- 00: SIGSEGV in ezc3d
@pytest.mark.parametrize("dataset, name, group, parameter", [
    (E, "static01_out.c3d", "POINT", "LABELS"),
    (E, "static01_out.c3d", "POINT", "DESCRIPTIONS"),
    (E, "normal01_out.c3d", "ANALOG", "LABELS"),
    (E, "normal01_out.c3d", "ANALOG", "UNITS"),
    (E, "normal01_out.c3d", "ANALOG", "DESCRIPTIONS"),
])
def test_00_char_parameter_with_zero_dimensions(tools, copy_from, case_dir, dataset, name, group, parameter):
    original = copy_from(dataset, name, case_dir)
    type_at, _ = tools.c3d_parameter_offsets(original, group, parameter)
    bad = tools.copy_edited(original, case_dir / f"bad_{name}", {type_at + 1: b"\x00"})
    proc = tools.run_limited(["myoforce", "info", bad.name], case_dir)
    msg = tools.one_error_line(proc, names=bad.name)
    assert f"{group}:{parameter} is a character parameter with 0 dimensions" in msg
    proc = _api(tools, case_dir, f"read_c3d({bad.name!r})")
    assert proc.returncode == 1 and "InputFileError" in proc.stderr, proc.stderr


# ----------------------------------------------------------------------------- 02: SIGSEGV in OpenSim's XML reader
@pytest.mark.parametrize("depth", [200_000, 20_000])
def test_02_deeply_nested_model(tools, copy_from, case_dir, depth):
    model = copy_from(GR, "subject01_simbody_scaled_here.osim", case_dir)
    text = model.read_text()
    at = text.index(">", text.index("<OpenSimDocument")) + 1
    model.write_text(text[:at] + "<a>" * depth + "</a>" * depth + text[at:])
    for name in ("subject01_walk1_ik.mot", "subject01_walk1_id.sto"):
        copy_from(GR, name, case_dir)
    copy_from(G, "gait2392_SO_Residual_Actuators.xml", case_dir)
    proc = tools.run_limited(["myoforce", "solve", "--model", model.name, "--kinematics", "subject01_walk1_ik.mot",
                              "--moments", "subject01_walk1_id.sto", "--method", "so-II", "--lowpass", "6",
                              "--actuators", "gait2392_SO_Residual_Actuators.xml", "--out", "out/so", "--no-progress"],
                             case_dir)
    msg = tools.one_error_line(proc, names=model.name)
    assert "nested more than 1000 deep" in msg
    assert not any((case_dir / "out").rglob("*.sto"))


# ----------------------------------------------------------------------------- 07, 08, 10: FIFO and /dev/zero
def test_07_fifo_named_c3d(tools, case_dir):
    os.mkfifo(case_dir / "normal01_out.c3d")
    proc = tools.run_limited(["myoforce", "emg", "normal01_out.c3d", "--preset", "hp30_lp6_o4", "--normalize", "peak",
                              "--out", "out/emg.sto"], case_dir, timeout=60)
    assert "named pipe (FIFO)" in tools.one_error_line(proc, names="normal01_out.c3d")
    assert list((case_dir / "out").iterdir()) == []


@pytest.mark.parametrize("special", ["fifo", "devzero"])
@pytest.mark.parametrize("reader, name", [("read_analog_csv", "subject01_walk1_grf.csv"),
                                          ("read_trc", "subject01_walk1.trc"), ("read_sto", "subject01_walk1_ik.mot"),
                                          ("read_c3d", "normal01_out.c3d")])
def test_08_10_special_file_behind_a_reader(tools, case_dir, special, reader, name):
    path = case_dir / name
    if special == "fifo":
        os.mkfifo(path)
    else:
        os.symlink("/dev/zero", path)
    proc = _api(tools, case_dir, f"{reader}({name!r})")
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert name in line and "(InputFileError)" in line
    assert ("named pipe" if special == "fifo" else "character device (a link to /dev/zero)") in line


# ----------------------------------------------------------------------------- 09, 12: last time 1e308
def _contact_inputs(copy_from, folder):
    for d, n in ((GR, "subject01_simbody_scaled_here.osim"), (GR, "subject01_walk1_ik.mot"),
                 (GR, "subject01_walk1_StaticOptimization_force.sto"), (G, "subject01_walk1_grf.mot"),
                 (G, "subject01_walk1_grf.xml"), (G, "gait2392_SO_Residual_Actuators.xml")):
        copy_from(d, n, folder)
    return ["myoforce", "contact", "--model", "subject01_simbody_scaled_here.osim",
            "--kinematics", "subject01_walk1_ik.mot", "--forces", "subject01_walk1_StaticOptimization_force.sto",
            "--grf", "subject01_walk1_grf.mot", "--external-loads", "subject01_walk1_grf.xml",
            "--actuators", "gait2392_SO_Residual_Actuators.xml", "--lowpass", "6", "--out", "out/contact.sto"]


@pytest.mark.parametrize("corrupted", ["subject01_walk1_grf.mot", "subject01_walk1_ik.mot"])
def test_09_12_last_time_1e308(tools, copy_from, case_dir, corrupted):
    argv = _contact_inputs(copy_from, case_dir)
    path = case_dir / corrupted
    path.write_text(_replace_last_time(path.read_text(), "1e308"))
    msg = tools.one_error_line(tools.run_limited(argv, case_dir, timeout=120), names=corrupted)
    assert "1e+308 s is beyond" in msg
    assert not (case_dir / "out" / "contact.sto").exists()


# ----------------------------------------------------------------------------- 15: scale setup garbage
def test_15_scale_setup_garbage(tools, copy_from, case_dir):
    for d, n in ((G, "gait2392_thelen2003muscle.osim"), (G, "subject01_static.trc"),
                 (G, "gait2392_Scale_MarkerSet.xml")):
        copy_from(d, n, case_dir)
    setup = case_dir / "subject01_Setup_Scale.xml"
    setup.write_bytes(bytes.fromhex("f91d92963598 40c5416b1eb8a4dd0ea9".replace(" ", "")))
    proc = tools.run_limited(["myoforce", "scale", "--model", "gait2392_thelen2003muscle.osim", "--static",
                              "subject01_static.trc", "--setup", setup.name, "--out", "out/scaled.osim"], case_dir)
    assert "is not well-formed XML" in tools.one_error_line(proc, names=setup.name)


# ----------------------------------------------------------------------------- 22: header count inf
@pytest.mark.parametrize("key, value", [("nColumns", "inf"), ("nRows", "nan"), ("nRows", "1e308"), ("nColumns", "-1")])
def test_22_header_count_not_a_count(shared_data, tmp_path, key, value):
    from myoforce.errors import InputFileError
    from myoforce.io import read_sto

    text = (shared_data(GR) / "subject01_walk1_ik.mot").read_text()
    path = tmp_path / "subject01_walk1_ik.mot"
    lines = [f"{key}={value}" if ln.startswith(f"{key}=") else ln for ln in text.split("\n")]
    path.write_text("\n".join(lines))
    with pytest.raises(InputFileError, match=rf"subject01_walk1_ik\.mot: header {key}='{value}'"):
        read_sto(path)


# ----------------------------------------------------------------------------- 41: IK weight inf
def test_41_ik_task_weight_inf(tools, copy_from, case_dir):
    copy_from(GR, "subject01_simbody_scaled_here.osim", case_dir)
    copy_from(G, "subject01_walk1.trc", case_dir)
    setup = copy_from(G, "subject01_Setup_IK.xml", case_dir)
    setup.write_text(setup.read_text().replace("<weight>1</weight>", "<weight>inf</weight>", 1))
    proc = tools.run_limited(["myoforce", "ik", "--model", "subject01_simbody_scaled_here.osim", "--markers",
                              "subject01_walk1.trc", "--tasks", setup.name, "--out", "out/ik.mot"], case_dir)
    assert "<weight> holds the non-finite number 'inf'" in tools.one_error_line(proc, names=setup.name)


# ----------------------------------------------------------------------------- 47: empty actuators file
def test_47_empty_actuators_file(tools, copy_from, case_dir):
    argv = _contact_inputs(copy_from, case_dir)
    (case_dir / "gait2392_SO_Residual_Actuators.xml").write_bytes(b"")
    msg = tools.one_error_line(tools.run_limited(argv, case_dir), names="gait2392_SO_Residual_Actuators.xml")
    assert "is empty" in msg


# ----------------------------------------------------------------------------- 50, 61, 65: C3D metadata
def test_50_control_character_in_point_units(tools, copy_from, case_dir):
    from myoforce.errors import InputFileError
    from myoforce.io import read_c3d

    original = copy_from(E, "static01_out.c3d", case_dir)
    _, data_at = tools.c3d_parameter_offsets(original, "POINT", "UNITS")
    for char in (b"\x1c", b"\n", b"\x01"):  # str.strip() drops \x1c and \n: "mm" would read as "m"
        bad = tools.copy_edited(original, case_dir / "static01_units.c3d", {data_at: char})
        with pytest.raises(InputFileError, match="POINT:UNITS entry 1 .* holds the control character"):
            read_c3d(bad)


@pytest.mark.parametrize("scale", [0.0, 1e-40, float("nan"), float("inf")])
def test_61_header_scale_factor(copy_from, case_dir, scale):
    from myoforce.errors import InputFileError
    from myoforce.io import read_c3d

    original = copy_from(C, "PS_ngait_og_ss1.c3d", case_dir)
    blob = bytearray(original.read_bytes())
    blob[12:16] = struct.pack("<f", scale)
    bad = case_dir / "PS_ngait_og_ss1_scale.c3d"
    bad.write_bytes(bytes(blob))
    with pytest.raises(InputFileError, match="PS_ngait_og_ss1_scale.c3d: (header scale factor|POINT:SCALE)"):
        read_c3d(bad)


@pytest.mark.parametrize("value", [1e-40, 0.0, -1e-40])
def test_61_point_scale_parameter(tools, copy_from, case_dir, value):
    from myoforce.errors import InputFileError
    from myoforce.io import read_c3d

    original = copy_from(C, "PS_ngait_og_ss1.c3d", case_dir)
    _, data_at = tools.c3d_parameter_offsets(original, "POINT", "SCALE")
    bad = tools.copy_edited(original, case_dir / "ss1_point_scale.c3d", {data_at: struct.pack("<f", value)})
    with pytest.raises(InputFileError, match="ss1_point_scale.c3d: POINT:SCALE"):
        read_c3d(bad)


@pytest.mark.parametrize("value, match", [(-1, "FORCE_PLATFORM:USED is -1"),
                                          (1, "FORCE_PLATFORM:TYPE describes 2 plate")])
def test_65_force_platform_used(tools, copy_from, case_dir, value, match):
    from myoforce.errors import InputFileError
    from myoforce.io import read_c3d

    original = copy_from(E, "normal01_out.c3d", case_dir)
    _, data_at = tools.c3d_parameter_offsets(original, "FORCE_PLATFORM", "USED")
    bad = tools.copy_edited(original, case_dir / "normal01_used.c3d", {data_at: struct.pack("<h", value)})
    with pytest.raises(InputFileError, match=match):
        read_c3d(bad)


def test_rate_and_frame_fields(tools, copy_from, case_dir):
    """POINT:RATE 1e-40 Hz, first/last frame swapped: typed errors, not a time base off by minutes."""
    from myoforce.errors import InputFileError
    from myoforce.io import read_c3d

    original = copy_from(C, "PS_ngait_og_ss1.c3d", case_dir)
    _, data_at = tools.c3d_parameter_offsets(original, "POINT", "RATE")
    bad = tools.copy_edited(original, case_dir / "ss1_rate.c3d", {data_at: struct.pack("<f", 1e-40)})
    with pytest.raises(InputFileError, match=r"POINT:RATE is 9\.99995e-41 Hz"):
        read_c3d(bad)
    blob = bytearray(original.read_bytes())
    blob[6:8], blob[8:10] = blob[8:10], blob[6:8]
    bad = case_dir / "ss1_swapped.c3d"
    bad.write_bytes(bytes(blob))
    with pytest.raises(InputFileError, match="header first frame 755 is after its last frame 611"):
        read_c3d(bad)


# ----------------------------------------------------------------------------- 52, 57: non-finite cells
def test_52_kinematics_column_of_1e308(tools, copy_from, case_dir):
    for d, n in ((GR, "subject01_simbody_scaled_here.osim"), (G, "subject01_walk1_grf.mot"),
                 (G, "subject01_walk1_grf.xml")):
        copy_from(d, n, case_dir)
    ik = copy_from(GR, "subject01_walk1_ik.mot", case_dir)
    lines = ik.read_text().split("\n")
    start = lines.index("endheader") + 2
    for i in range(start, len(lines)):
        cells = lines[i].split("\t")
        if len(cells) > 3:
            cells[3] = "1e308"
            lines[i] = "\t".join(cells)
    ik.write_text("\n".join(lines))
    proc = tools.run_limited(["myoforce", "id", "--model", "subject01_simbody_scaled_here.osim", "--kinematics",
                              ik.name, "--grf", "subject01_walk1_grf.mot", "--lowpass", "6", "--out", "out/id.sto"],
                             case_dir)
    msg = tools.one_error_line(proc, names=ik.name)
    assert "beyond the plausible range" in msg and f"line {start + 1}" in msg
    assert list((case_dir / "out").iterdir()) == []


def test_57_nan_cell_in_forces(tools, copy_from, case_dir):
    argv = _contact_inputs(copy_from, case_dir)
    forces = case_dir / "subject01_walk1_StaticOptimization_force.sto"
    lines = forces.read_text().split("\n")
    cells = lines[19].split("\t")
    cells[14] = "nan"
    lines[19] = "\t".join(cells)
    forces.write_text("\n".join(lines))
    msg = tools.one_error_line(tools.run_limited(argv, case_dir), names=forces.name)
    assert "line 20" in msg and "NaN" in msg
    assert not (case_dir / "out" / "contact.sto").exists()


def test_reproducer_files_are_what_this_module_builds(shared_data):
    """The corruptions built above are those of the shared cases (checked where the case ships a
    file): the last time of 09/12, the header of 22, the weight of 41."""
    root = shared_data(G).parent.parent / "reliability-cases"
    if not root.is_dir():
        pytest.skip(f"{root} not found")
    case09 = next(root.glob("09-*")) / "subject01_walk1_grf.mot.gz"
    mine = _replace_last_time((shared_data(G) / "subject01_walk1_grf.mot").read_text(), "1e308")
    theirs = gzip.decompress(case09.read_bytes()).decode()
    assert mine.split("\n")[-2].split("\t")[0] == theirs.rstrip("\n").split("\n")[-1].split("\t")[0] == "1e308"
    case22 = next(root.glob("22-*")) / "subject01_walk1_ik.mot"
    assert "nColumns=inf" in case22.read_text()
    case41 = next(root.glob("41-*")) / "subject01_Setup_IK.xml"
    assert "<weight>inf</weight>" in case41.read_text()
