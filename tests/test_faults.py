"""Every command against one table of bad inputs and faults.

Each row is a command line (built in a fresh working folder) and the one-line error it must
end with.  For every row: exit code 2 (130 for an interruption), exactly one line on stderr,
no traceback, nothing written outside the working folder, and nothing left in it but the
inputs the row set up (or, where a row says so, a resumable ``.partial``).  Rows marked
``before_work`` also make every propagation, simulation and Monte Carlo chunk fail loudly:
their error must come before any of them starts.

The families (one ``family`` value each): ``outputs`` (every output, primary or secondary,
checked before the work: folder, extension, nothing in the way), ``disk`` (a write that fails
mid-run), ``limits`` (size and span checks before the work, mismatched inputs), ``interrupt``
(interrupted or failed runs leave nothing unusable), ``damaged`` (every reader turns damage
into one line naming the file), ``name`` (a scenario name is never a path), ``telemetry``
(duplicate rows, Sun rows in eclipse, a byte-order mark), ``no-go`` (a plan that violates a
constraint exits 3 with one line and keeps its plan file; 0 with ``--report-only``) and
``defaults``.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import shutil
from pathlib import Path
from typing import Callable

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.scenarios.loader import builtin_text

ROOT = Path(__file__).parents[1]
AMF = ROOT / "docs" / "examples" / "marecs-a-amf.toml"
PLAN = ["plan", "marecs-a", "--firing-apogee", "2", "--target-ra-deg", "10", "--target-dec-deg", "-20",
        "--samples", "64", "--sensitivity-samples", "0", "--quiet"]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Result files the rows read (written once, by the commands): a run, a batch and its telemetry."""
    d = tmp_path_factory.mktemp("made")
    assert main(["propagate", "marecs-a", "-o", str(d / "run.h5"), "--quiet", "--seed", "1"]) == 0
    assert main(["batch", "marecs-a-ses", "--seed", "2", "-o", str(d / "b.h5"), "--write-measurements",
                 str(d / "tm.csv")]) == 0
    # the same batch file dated in another scenario's year: another scenario's estimate
    shutil.copy(d / "b.h5", d / "other.h5")
    with h5py.File(d / "other.h5", "r+") as f:
        f.attrs["epoch"] = "2024-06-15T00:00:00.000Z"
    return d


@dataclasses.dataclass(frozen=True)
class Row:
    """One bad input: ``argv(folder, made)`` -> the command line; ``message``: a part of the one error line."""

    id: str
    family: str
    argv: Callable
    message: str
    before_work: bool = True
    code: int = 2
    leaves: tuple = ()


def _write(folder: Path, name: str, text: str | bytes) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def _campaign_text(final_inclination_deg: str) -> str:
    """spinner-leop with its three burns as shares of one [campaign] final orbit (35 480 km)."""
    head = builtin_text("spinner-leop").split("[[apogee_burn]]")[0]
    burns = "".join(f'[[apogee_burn]]\napogee = {a}\ntarget = "campaign"\n\n' for a in (4, 6, 8))
    return (head + burns + "[campaign]\nfinal_perigee_altitude_km = 35480.0\n"
            f"final_inclination_deg = {final_inclination_deg}\n")


def _scenario(folder: Path, name: str, old: str, new: str, base: str | None = "marecs-a") -> Path:
    """A built-in scenario (None: the worked example ``AMF``) with ``old`` replaced by ``new``."""
    text = AMF.read_text() if base is None else builtin_text(base)
    assert old in text, old
    return _write(folder, name, text.replace(old, new))


def _truncated_opm(folder: Path) -> Path:
    _write(folder, "cut.opm", "CCSDS_OPM_VERS = 2.0\nCREATION_DATE = 2026-12-16T00:00:00\nORIGINATOR = TEST\n"
                              "OBJECT_NAME = MARECS-A\nOBJECT_ID = 1981-122A\nCENTER_NAME = EARTH\n"
                              "REF_FRAME = EME2000\nTIME_SYSTEM = UTC\nEPOCH = 1981-12-20T00:00:00.000\nX = 6578.1\n")
    return _opm_scenario(folder)


def _hostile_opm(folder: Path) -> Path:
    laughs = "".join(f'<!ENTITY l{k} "{"&l%d;" % (k - 1) * 10 if k else "lol"}">' for k in range(9))
    _write(folder, "cut.opm", f'<?xml version="1.0"?>\n<!DOCTYPE opm [{laughs}]>\n<opm><header>&l8;</header></opm>\n')
    return _opm_scenario(folder)


def _opm_scenario(folder: Path) -> Path:
    text = builtin_text("marecs-a")
    start, end = text.index("[orbit]"), text.index("[attitude]")
    return _write(folder, "opm.toml", text[:start] + '[orbit]\ninput = "opm"\nopm_file = "cut.opm"\n\n' + text[end:])


def _garbage_partial(folder: Path, output: str) -> None:
    _write(folder, output + ".partial", b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 4)


def _damaged_run(folder: Path, made: Path) -> Path:
    """The run file with a compressed block of one record overwritten, and another record no longer numbers."""
    path = folder / "bad.h5"
    shutil.copy(made / "run.h5", path)
    with h5py.File(path, "r") as f:
        offset = f["perigee/altitude"].id.get_chunk_info(0).byte_offset  # a compressed, checksummed chunk
    with open(path, "r+b") as fh:
        fh.seek(offset)
        fh.write(b"\xff" * 64)
    with h5py.File(path, "r+") as f:  # and a record whose type is no longer a number
        del f["perigee/delta_z"]
        f["perigee/delta_z"] = np.array([b"garbage"] * 4)
    return path


def _telemetry(made: Path, folder: Path, edit) -> Path:
    lines = (made / "tm.csv").read_text().splitlines()
    return _write(folder, "tm.csv", edit(lines))


def _in_shadow(lines):
    """A Sun-aspect row 30 s after the epoch: marecs-a-ses is in the Earth's shadow then (a 30-s scan of
    the truth arc's own shadow function finds 87 shadowed samples, the first at 0 s)."""
    return "\n".join(lines[:1] + ["1981-12-20T00:00:30Z,sun,sun_aspect,87.0"] + lines[1:]) + "\n"


def _duplicate(lines):
    return "\n".join(lines[:5] + [lines[4]] + lines[5:]) + "\n"


ROWS = [
    # --- outputs: every output checked before the work ---
    Row("plan-report-pdf", "outputs", lambda d, m: PLAN + ["--report", "x.pdf"], "--report 'x.pdf': must end in .txt"),
    Row("plan-report-no-folder", "outputs", lambda d, m: PLAN + ["--report", "none/x.txt"],
        "--report 'none/x.txt': folder 'none' does not exist"),
    Row("plan-report-folder-is-file", "outputs", lambda d, m: (_write(d, "f", ""), PLAN + ["--report", "f/x.txt"])[1],
        "--report 'f/x.txt': 'f' is a file, not a folder", leaves=("f",)),
    Row("plan-report-is-folder", "outputs", lambda d, m: ((d / "r.txt").mkdir(), PLAN + ["--report", "r.txt"])[1],
        "--report 'r.txt' is a folder", leaves=("r.txt",)),
    Row("plan-ccsds-txt", "outputs", lambda d, m: PLAN + ["--ccsds", "apm.txt"], "--ccsds 'apm.txt': must end in .xml"),
    Row("plan-ccsds-exists", "outputs", lambda d, m: (_write(d, "a.xml", "x"), PLAN + ["--ccsds", "a.xml"])[1],
        "--ccsds 'a.xml' exists; use --overwrite", leaves=("a.xml",)),
    Row("plan-plots-no-folder", "outputs", lambda d, m: PLAN + ["--plots", "none/p"],
        "--plots 'none/p': folder 'none' does not exist"),
    Row("plan-output-txt", "outputs", lambda d, m: PLAN + ["-o", "plan.txt"], "-o 'plan.txt': must end in .h5"),
    Row("montecarlo-plots-folder-is-file", "outputs",
        lambda d, m: (_write(d, "f", ""), ["montecarlo", "marecs-a", "--samples", "8", "--plots", "f/p"])[1],
        "--plots 'f/p': 'f' is a file, not a folder", leaves=("f",)),
    Row("propagate-output-csv", "outputs", lambda d, m: ["propagate", "marecs-a", "-o", "run.csv"],
        "-o 'run.csv': must end in .h5"),
    Row("filter-output-no-folder", "outputs", lambda d, m: ["filter", "marecs-a-ses", "-o", "none/f.h5"],
        "-o 'none/f.h5': folder 'none' does not exist"),
    Row("batch-output-no-folder", "outputs", lambda d, m: ["batch", "marecs-a-ses", "-o", "none/b.h5"],
        "-o 'none/b.h5': folder 'none' does not exist"),
    Row("batch-write-measurements-no-folder", "outputs",
        lambda d, m: ["batch", "marecs-a-ses", "--write-measurements", "none/tm.csv"],
        "--write-measurements 'none/tm.csv': folder 'none' does not exist"),
    Row("batch-write-measurements-extension", "outputs",
        lambda d, m: ["batch", "marecs-a-ses", "--write-measurements", "tm.txt"],
        "--write-measurements 'tm.txt': must end in .csv"),
    Row("batch-write-measurements-folder", "outputs",
        lambda d, m: ((d / "dir.csv").mkdir(), ["batch", "marecs-a-ses", "--write-measurements", "dir.csv",
                                                "--overwrite"])[1],
        "--write-measurements 'dir.csv' is a folder", leaves=("dir.csv",)),
    Row("batch-plot-pdf", "outputs", lambda d, m: ["batch", "marecs-a-ses", "--plot", "obs.pdf"],
        "--plot 'obs.pdf': must end in .png"),
    Row("batch-plot-no-folder", "outputs", lambda d, m: ["batch", "marecs-a-ses", "--plot", "none/obs.png"],
        "--plot 'none/obs.png': folder 'none' does not exist"),
    Row("batch-calibrate-extension", "outputs", lambda d, m: ["batch", "marecs-a-ses", "--calibrate", "cal.txt"],
        "--calibrate 'cal.txt': must end in .toml"),
    Row("batch-calibrate-no-folder", "outputs", lambda d, m: ["batch", "marecs-a-ses", "--calibrate", "none/c.toml"],
        "--calibrate 'none/c.toml': folder 'none' does not exist"),
    Row("plot-folder-under-a-file", "outputs",
        lambda d, m: (_write(d, "f", ""), ["plot", str(m / "run.h5"), "-o", "f/plots"])[1],
        "-o 'f/plots': 'f' is a file, not a folder", leaves=("f",)),
    Row("timeline-output-txt", "outputs", lambda d, m: ["timeline", "marecs-a", "--days", "1", "-o", "t.txt"],
        "-o 't.txt': must end in .csv"),
    Row("timeline-plot-no-folder", "outputs",
        lambda d, m: ["timeline", "marecs-a", "--days", "1", "-o", "t.csv", "--plot", "none/t.png"],
        "--plot 'none/t.png': folder 'none' does not exist"),
    Row("propagate-burns-csv-extension", "outputs",
        lambda d, m: ["propagate", "spinner-leop", "--burns-csv", "burns.txt"], "--burns-csv 'burns.txt': must end in .csv"),
    Row("plan-burns-csv-extension", "outputs",
        lambda d, m: ["plan", "spinner-leop", "--samples", "8", "--burns-csv", "burns.txt"],
        "--burns-csv 'burns.txt': must end in .csv"),
    Row("plan-burns-csv-exists", "outputs",
        lambda d, m: (_write(d, "b.csv", "x"), ["plan", "spinner-leop", "--samples", "8", "--burns-csv", "b.csv"])[1],
        "--burns-csv 'b.csv' exists; use --overwrite to replace it", leaves=("b.csv",)),
    Row("plan-burns-csv-without-burns", "outputs", lambda d, m: PLAN + ["--burns-csv", "b.csv"],
        "--burns-csv: scenario 'marecs-a' has no [[apogee_burn]] tables (--ccsds-dir writes the [firing] burn's "
        "burns.csv)"),
    Row("plan-campaign-firing-apogee", "limits",
        lambda d, m: ["plan", "spinner-leop", "--samples", "8", "--firing-apogee", "2"],
        "--firing-apogee: scenario 'spinner-leop' has [[apogee_burn]] tables; its campaign plan takes the burns and "
        "targets from them and runs in one process"),
    Row("plan-campaign-ccsds-dir-missing", "outputs",
        lambda d, m: ["plan", "spinner-leop", "--samples", "8", "--ccsds-dir", "none"],
        "--ccsds-dir none: not an existing folder"),
    Row("plan-campaign-opm-exists", "outputs",
        lambda d, m: ((d / "c").mkdir(), _write(d, "c/campaign.opm", "x"),
                      ["plan", "spinner-leop", "--samples", "8", "--ccsds-dir", "c"])[2],
        "--ccsds-dir 'c/campaign.opm' exists; use --overwrite", leaves=("c", "c/campaign.opm")),
    Row("plan-ccsds-dir-no-mass", "limits",
        lambda d, m: ((d / "c").mkdir(), ["plan", str(_scenario(d, "nomass.toml", "mass_kg = 1000.0\n", "", base=None)),
                                          "--samples", "16", "--sensitivity-samples", "0", "--quiet",
                                          "--ccsds-dir", "c"])[1],
        "--ccsds-dir with [[manoeuvre]] needs the satellite mass: [spacecraft] wet_mass_kg, [attitude] mass_kg or "
        "[drag] mass_kg", leaves=("c", "nomass.toml")),
    Row("plan-campaign-report-extension", "outputs",
        lambda d, m: ["plan", "spinner-leop", "--samples", "8", "--report", "r.pdf"],
        "--report 'r.pdf': must end in .txt or .html or .htm"),
    Row("propagate-pulses-csv-extension", "outputs",
        lambda d, m: ["propagate", str(AMF), "--pulses-csv", "pulses.txt"], "--pulses-csv 'pulses.txt': must end in .csv"),
    Row("propagate-campaign-aem-ensemble", "outputs",
        lambda d, m: ["propagate", "spinner-leop-fixed", "--samples", "2", "--aem", "x.aem"],
        "--aem with --samples 2: a scenario with [[apogee_burn]] tables (spinner-leop-fixed) writes member 0's"),
    Row("propagate-campaign-oem-before-epoch", "outputs",
        lambda d, m: ["propagate", "spinner-leop-fixed", "--oem", "x.oem", "--oem-start", "2026-09-20T00:00:00"],
        "--oem-start 2026-09-20T00:00:00 is before the scenario's epoch"),
    Row("propagate-oem-no-folder", "outputs", lambda d, m: ["propagate", "marecs-a", "--oem", "none/o.oem"],
        "--oem 'none/o.oem': folder 'none' does not exist"),
    Row("plan-ccsds-dir-missing", "outputs", lambda d, m: PLAN + ["--ccsds-dir", "none"],
        "--ccsds-dir none: not an existing folder"),
    Row("summary-csv-extension", "outputs", lambda d, m: ["summary", str(m / "run.h5"), "--csv", "s.txt"],
        "--csv 's.txt': must end in .csv", before_work=False),
    # --- limits: sizes and spans refused before the work; mismatched inputs ---
    Row("montecarlo-1e12-samples", "limits", lambda d, m: ["montecarlo", "marecs-a", "--samples", str(10**12)],
        "--samples 1000000000000 needs about"),
    Row("plan-1e12-samples", "limits", lambda d, m: PLAN + ["--samples", str(10**12)], "--samples 1000000000000 needs about"),
    Row("plan-firing-epoch-beyond", "limits", lambda d, m: PLAN[:2] + ["--firing-epoch", "2049-01-01"] + PLAN[4:],
        "firing epoch 2049-01-01T00:00:00 is beyond the propagation"),
    Row("montecarlo-block-size-0", "limits", lambda d, m: ["montecarlo", "marecs-a", "--samples", "8", "--block-size", "0"],
        "--block-size must be an integer >= 1, got 0"),
    Row("montecarlo-chunk-size-0", "limits", lambda d, m: ["montecarlo", "marecs-a", "--samples", "8", "--chunk-size", "0"],
        "--chunk-size must be an integer >= 1, got 0"),
    Row("montecarlo-samples-0", "limits", lambda d, m: ["montecarlo", "marecs-a", "--samples", "0"],
        "--samples must be an integer >= 1, got 0"),
    Row("batch-huge-seed", "limits", lambda d, m: ["batch", "marecs-a-ses", "--seed", str(10**27)],
        "--seed must be an integer in [0, 2**63 - 1]"),
    Row("manoeuvre-huge-seed", "limits", lambda d, m: ["manoeuvre", str(AMF), "--seed", "-1"],
        "--seed must be an integer in [0, 2**63 - 1]"),
    Row("propagate-record-unknown-field", "limits", lambda d, m: ["propagate", "marecs-a", "--record", "delta_z,rho"],
        "--record: unknown field 'rho'; allowed: default, all, epoch, mean_elements"),
    Row("propagate-1e12-samples", "limits", lambda d, m: ["propagate", "marecs-a", "--samples", str(10**12)],
        "--revolutions 3 with 1000000000000 member(s) in memory needs about"),
    Row("manoeuvre-weak-thrusters", "limits",
        lambda d, m: ["manoeuvre", str(_write(d, "weak.toml", AMF.read_text().replace("thrust_N = 20.0",
                                                                                      "thrust_N = 0.0001")))],
        "pulses, more than the 100000 allowed", leaves=("weak.toml",), before_work=False),  # after the nominal
    # apogee state (one member, a few passes): the slew's length needs it
    Row("montecarlo-initial-from-other-scenario", "limits",
        lambda d, m: ["montecarlo", "marecs-a", "--samples", "8", "--initial-from", str(m / "other.h5")],
        "belongs to another scenario (its arc starts at 2024-06-15T00:00:00, the scenario's at 1981-12-20T00:00:00)"),
    Row("plan-initial-from-other-scenario", "limits",
        lambda d, m: PLAN + ["--initial-from", str(m / "other.h5")],
        "belongs to another scenario (its arc starts at 2024-06-15T00:00:00", before_work=False),
    Row("manoeuvre-initial-from-other-scenario", "limits",
        lambda d, m: ["manoeuvre", str(AMF), "--initial-from", str(m / "other.h5")],
        "belongs to another scenario (its arc starts at 2024-06-15T00:00:00", before_work=False),  # these two read
    # the file at the nominal manoeuvre or firing epoch (one member stepped to it, a few passes)
    Row("check-bad-thrust-direction", "limits",
        lambda d, m: ["scenario", "check", str(_scenario(d, "dir.toml", "[[manoeuvre]]\napogee = 1\n",
                                                         '[[manoeuvre]]\napogee = 1\nthrust_direction = "x"\n',
                                                         base=None))],
        "key 'manoeuvre[0].thrust_direction'", leaves=("dir.toml",)),
    Row("check-propellant-over-budget", "limits",  # 0.076 kg of reorientation pulses against 0.05 kg
        lambda d, m: ["scenario", "check", str(_write(d, "budget.toml", AMF.read_text() + "\n[spacecraft]\n"
                                                      "wet_mass_kg = 1000.0\npropellant_kg = 0.05\n"
                                                      "dry_axial_inertia_kg_m2 = 300.0\n"
                                                      "dry_transverse_inertia_kg_m2 = 250.0\n"))],
        "key 'spacecraft.propellant_kg': the manoeuvres and burns need 0.076 kg", before_work=False,
        leaves=("budget.toml",)),  # the nominal chain is planned (propagated) to count its propellant
    Row("check-determination-arc-after-its-manoeuvre", "limits",  # the arc is placed on the planned chain
        lambda d, m: ["scenario", "check", str(_scenario(d, "arc.toml", "end_h = 10.0", "end_h = 11.0",
                                                         base="spinner-leop-loop"))],
        "key 'determination[0].end_h': must be <= 10.476 h", before_work=False, leaves=("arc.toml",)),
    Row("check-determination-not-after-a-manoeuvre", "limits",
        lambda d, m: ["scenario", "check", str(_scenario(d, "det.toml", "[[determination]]\napogee = 3",
                                                         "[[determination]]\napogee = 2", base="spinner-leop-loop"))],
        "key 'determination[0].apogee': must be the apogee of a [[manoeuvre]] after the first",
        leaves=("det.toml",)),
    Row("check-campaign-final-orbit-unreachable", "limits",  # i = 0 at apogee 8, 1.3 deg from the node
        lambda d, m: ["scenario", "check", str(_write(d, "geo.toml", _campaign_text("0.0")))],
        "key 'campaign.final_inclination_deg': the target orbit (perigee 35480.0 km, i 0.0000 deg) is not reachable",
        before_work=False, leaves=("geo.toml",)),  # the burns before the last are solved and flown
    Row("plan-campaign-final-orbit-unreachable", "limits",  # named before any Monte Carlo member is flown
        lambda d, m: ["plan", str(_write(d, "geo.toml", _campaign_text("0.0"))), "--samples", "8"],
        "the nearest reachable: perigee", before_work=False, leaves=("geo.toml",)),
    # --- damaged inputs: one line naming the file ---
    Row("check-truncated-opm", "damaged", lambda d, m: ["scenario", "check", str(_truncated_opm(d))],
        "cut.opm: incomplete OPM", leaves=("cut.opm", "opm.toml")),
    Row("propagate-truncated-opm", "damaged", lambda d, m: ["propagate", str(_truncated_opm(d))],
        "cut.opm: incomplete OPM", leaves=("cut.opm", "opm.toml")),
    Row("check-hostile-xml", "damaged", lambda d, m: ["scenario", "check", str(_hostile_opm(d))],
        "cut.opm: XML with a document type declaration (DTD) or entities is refused", leaves=("cut.opm", "opm.toml")),
    Row("summary-corrupted-block", "damaged", lambda d, m: ["summary", str(_damaged_run(d, m))],
        "bad.h5' cannot be read: it is damaged or incomplete", leaves=("bad.h5",)),
    Row("plot-corrupted-block", "damaged", lambda d, m: ["plot", str(_damaged_run(d, m))],
        "bad.h5' cannot be read: it is damaged or incomplete", leaves=("bad.h5",)),
    Row("summary-empty-file", "damaged", lambda d, m: ["summary", str(_write(d, "e.h5", b""))],
        "e.h5' is not an HDF5 file", leaves=("e.h5",)),
    Row("batch-without-earth-sensors", "damaged", lambda d, m: ["batch", "marecs-a"],
        "has no [earth_sensors] table", before_work=False),
    Row("propagate-garbage-partial", "damaged",
        lambda d, m: (_garbage_partial(d, "run.h5"), ["propagate", "marecs-a", "-o", "run.h5", "--resume"])[1],
        "run.h5.partial' cannot be read: it is damaged", leaves=("run.h5.partial",)),
    Row("montecarlo-garbage-partial", "damaged",
        lambda d, m: (_garbage_partial(d, "marecs-a-montecarlo.h5"),
                      ["montecarlo", "marecs-a", "--samples", "8", "--resume"])[1],
        "marecs-a-montecarlo.h5.partial' cannot be read: it is damaged", leaves=("marecs-a-montecarlo.h5.partial",)),
    Row("scenario-not-utf8", "damaged", lambda d, m: ["scenario", "check", str(_write(d, "s.toml", b"name = \xff\n"))],
        "s.toml: not UTF-8 text", leaves=("s.toml",)),
    Row("filter-binary-telemetry", "damaged",
        lambda d, m: ["filter", "marecs-a-ses", "--measurements", str(_write(d, "tm.csv", bytes(range(256))))],
        "tm.csv", leaves=("tm.csv",), before_work=False),
    # --- interrupted or failed runs ---
    Row("montecarlo-reentering", "interrupt",
        lambda d, m: ["montecarlo", str(_scenario(d, "low.toml", "reentry_altitude_km = 100.0",
                                                  "reentry_altitude_km = 250.0")), "--samples", "1"],
        "", before_work=False, code=0, leaves=("low.toml", "marecs-a-montecarlo.h5")),
    # --- a NO-GO plan: exit code 3, one line, the plan file kept (cli/plan.py) ---
    Row("plan-no-go", "no-go",
        lambda d, m: ["plan", str(_scenario(d, "hot.toml", "target_inclination_deg = 1.0",
                                            "target_inclination_deg = 1.0\nsun_aspect_max_deg = 80.0", base=None)),
                      "--samples", "64", "--sensitivity-samples", "0", "--quiet", "-o", "p.h5"],
        "gtoattitude plan: NO-GO (burn at apogee 3: sun aspect); exit code 3 (--report-only: exit 0)",
        before_work=False, code=3, leaves=("hot.toml", "p.h5")),
    Row("plan-no-go-report-only", "no-go",
        lambda d, m: ["plan", str(_scenario(d, "hot.toml", "target_inclination_deg = 1.0",
                                            "target_inclination_deg = 1.0\nsun_aspect_max_deg = 80.0", base=None)),
                      "--samples", "64", "--sensitivity-samples", "0", "--quiet", "-o", "p.h5", "--report-only"],
        "", before_work=False, code=0, leaves=("hot.toml", "p.h5")),
    Row("plan-campaign-no-go", "no-go",
        lambda d, m: ["plan", str(_scenario(d, "band.toml", "apogee = 6\n", "apogee = 6\nsun_aspect_min_deg = 68.5\n",
                                            base="spinner-leop")), "--samples", "8", "--quiet", "-o", "p.h5"],
        "gtoattitude plan: NO-GO (burn at apogee 6: sun aspect); exit code 3 (--report-only: exit 0)",
        before_work=False, code=3, leaves=("band.toml", "p.h5")),
    Row("plan-campaign-no-go-report-only", "no-go",
        lambda d, m: ["plan", str(_scenario(d, "band.toml", "apogee = 6\n", "apogee = 6\nsun_aspect_min_deg = 68.5\n",
                                            base="spinner-leop")), "--samples", "8", "--quiet", "-o", "p.h5",
                      "--report-only"],
        "", before_work=False, code=0, leaves=("band.toml", "p.h5")),
    Row("apogee-burn-sun-band-order", "limits",
        lambda d, m: ["scenario", "check", str(_scenario(d, "band.toml", "apogee = 6\n", "apogee = 6\nsun_aspect_min_deg = "
                                                         "100.0\nsun_aspect_max_deg = 90.0\n", base="spinner-leop"))],
        "key 'apogee_burn[1].sun_aspect_max_deg': must be > 'apogee_burn[1].sun_aspect_min_deg' = 100.0, got 90.0",
        leaves=("band.toml",)),
    Row("constraints-power-band-order", "limits",
        lambda d, m: ["scenario", "check", str(_write(d, "power.toml", builtin_text("spinner-leop")
                                                      + "\n[constraints]\npower_sun_angle_min_deg = 100.0\n"
                                                        "power_sun_angle_max_deg = 90.0\n"))],
        "key 'constraints.power_sun_angle_max_deg': must be > 'constraints.power_sun_angle_min_deg' = 100.0, got 90.0",
        leaves=("power.toml",)),
    Row("constraints-power-band-range", "limits",
        lambda d, m: ["plan", str(_write(d, "power.toml", AMF.read_text()
                                         + "\n[constraints]\npower_sun_angle_min_deg = 190.0\n")), "--samples", "8"],
        "key 'constraints.power_sun_angle_min_deg'", leaves=("power.toml",)),
    Row("plan-campaign-power-no-go", "no-go",
        lambda d, m: ["plan", str(_write(d, "power.toml", builtin_text("spinner-leop")
                                         + "\n[constraints]\npower_sun_angle_max_deg = 68.0\n")),
                      "--samples", "8", "--quiet", "-o", "p.h5"],
        "gtoattitude plan: NO-GO (burn at apogee 4: power sun angle; burn at apogee 6: power sun angle); exit code 3 "
        "(--report-only: exit 0)", before_work=False, code=3, leaves=("power.toml", "p.h5")),
    Row("montecarlo-campaign-revolutions", "limits",
        lambda d, m: ["montecarlo", "spinner-leop", "--samples", "8", "--revolutions", "4"],
        "--revolutions: scenario 'spinner-leop' has [[apogee_burn]] tables; its Monte Carlo flies every member from "
        "the epoch through the burns, in one process"),
    Row("montecarlo-campaign-initial-from", "limits",
        lambda d, m: ["montecarlo", "spinner-leop", "--samples", "8", "--initial-from", str(m / "b.h5")],
        "--initial-from: scenario 'spinner-leop' has [[apogee_burn]] tables; its Monte Carlo flies every member"),
    Row("montecarlo-campaign-one-sample", "limits",
        lambda d, m: ["montecarlo", "spinner-leop", "--samples", "1"],
        "--samples must be an integer >= 2 for the campaign Monte Carlo, got 1"),
    # --- a scenario name is never a path ---
    Row("propagate-name-with-separators", "name",
        lambda d, m: ["propagate", str(_scenario(d, "evil.toml", 'name = "marecs-a"', 'name = "../../etc/evil"'))],
        "", code=0, leaves=("evil.toml", "____etc_evil-propagate.h5"), before_work=False),
    Row("propagate-empty-name", "name",
        lambda d, m: ["propagate", str(_scenario(d, "empty.toml", 'name = "marecs-a"', 'name = ""'))],
        "", code=0, leaves=("empty.toml", "scenario-propagate.h5"), before_work=False),
    # --- telemetry screening ---
    Row("batch-duplicated-row", "telemetry",
        lambda d, m: ["batch", "marecs-a-ses", "--measurements", str(_telemetry(m, d, _duplicate))],
        "tm.csv, line 6: the same row as line 5 (time, sensor and type); 1 duplicated row in all",
        before_work=False, leaves=("tm.csv",)),
    Row("batch-sun-row-in-shadow", "telemetry",
        lambda d, m: ["batch", "marecs-a-ses", "--measurements", str(_telemetry(m, d, _in_shadow))],
        "tm.csv, line 2: a Sun-aspect row at 30.0 s from the scenario epoch lies in the Earth's shadow (conical), "
        "where the Sun sensor sees no Sun; 1 such row in all", before_work=False, leaves=("tm.csv",)),
    Row("filter-sun-row-in-shadow", "telemetry",
        lambda d, m: ["filter", "marecs-a-ses", "--measurements", str(_telemetry(m, d, _in_shadow))],
        "lies in the Earth's shadow (conical)", before_work=False, leaves=("tm.csv",)),
    Row("filter-duplicated-row", "telemetry",
        lambda d, m: ["filter", "marecs-a-ses", "--measurements", str(_telemetry(m, d, _duplicate))],
        "tm.csv, line 6: the same row as line 5", before_work=False, leaves=("tm.csv",)),
    Row("filter-report-epoch-not-utc", "telemetry",
        lambda d, m: ["filter", "marecs-a-ses", "--measurements", str(_telemetry(m, d, lambda t: "\n".join(t) + "\n")),
                      "--report-epoch", "tomorrow"],
        "--report-epoch must be an ISO UTC time (e.g. 1981-12-21T00:00:00Z), got 'tomorrow'", leaves=("tm.csv",)),
    Row("filter-report-epoch-without-measurements", "range",
        lambda d, m: ["filter", "marecs-a-ses", "--report-epoch", "1981-12-21T00:00:00Z"],
        "--report-epoch needs --measurements"),
]


def _import_everything():
    """Import every module once, so that names bound by ``from x import f`` are the real ``f``, not a patch."""
    import gtoattitude

    for info in pkgutil.walk_packages(gtoattitude.__path__, "gtoattitude."):
        if not info.name.endswith("__main__"):  # that one runs the command line
            importlib.import_module(info.name)


def _refuse_work(monkeypatch):
    """Make every propagation, simulation and Monte Carlo chunk fail loudly: an error must come before it."""
    _import_everything()
    def work(*args, **kwargs):
        raise AssertionError("the work started before the input was refused")

    for target in ("gtoattitude.montecarlo.runner.compute_chunk", "gtoattitude.scenarios.build.propagate_chunks",
                   "gtoattitude.firing.timeline.scenario_timeline", "gtoattitude.firing.campaign.fly_campaign",
                   "gtoattitude.estimation.filter_runs.simulate_truth", "gtoattitude.firing.planning.solve_prebias",
                   "gtoattitude.montecarlo.propagation.propagate_ensemble"):
        monkeypatch.setattr(target, work)


def _files(folder: Path) -> set:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


SLOW = {"plan-campaign-no-go", "plan-campaign-no-go-report-only", "plan-campaign-power-no-go",
        "check-campaign-final-orbit-unreachable", "check-determination-arc-after-its-manoeuvre"}
"""Rows of the full suite only: their campaign plan is what
tests/firing/test_campaign_constraints.py::test_plan_exits_3_on_a_violated_burn_and_0_with_report_only runs
(the same band.toml, exit 3 with this line, exit 0 with --report-only, the kept file's summary), and the
``plan-no-go`` rows keep the fault checks of cli/plan.py's exit 3 in the fast loop.  The campaign's power
NO-GO (~3 s, the three burns solved and 8 members flown): the same exit 3 as that sun-aspect one, the campaign's
power band decided by tests/firing/test_campaign_constraints.py::test_power_sun_band_over_each_campaign_burn
and the power line of the NO-GO (two events joined) printed by
tests/test_cli_manoeuvre_plan.py::test_power_sun_band_decides_with_its_violated_intervals.  The unreachable
final orbit's ``scenario check`` (~3 s, burns 1 and 2 solved first): the same geo.toml, message and exit 2 are
tests/firing/test_sequence.py::test_scenario_check_names_an_unreachable_final_orbit's (with its line), and the
``plan`` row of the same file stays.  The arc after its
manoeuvre (``scenario check`` of spinner-leop-loop, its chain planned, ~6 s): the same edit and message are
tests/firing/test_closed_loop.py::test_scenario_check_refuses_an_arc_that_does_not_fit's (``check_chain`` on the
session's campaign, ~1.5 s), and the other ``check-determination`` row keeps this scenario's one-line
``scenario check`` refusal in the fast loop."""


@pytest.mark.parametrize("row", [pytest.param(r, marks=pytest.mark.slow) if r.id in SLOW else r for r in ROWS],
                         ids=[f"{r.family}:{r.id}" for r in ROWS])
def test_bad_input(row, made, tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [str(a) for a in row.argv(work, made)]
    before = _files(work)
    if row.before_work:
        _refuse_work(monkeypatch)
    code = main(argv + (["--quiet"] if argv[0] in ("propagate", "filter", "montecarlo") else []))
    err = capsys.readouterr().err
    assert code == row.code, err
    lines = err.strip().splitlines()
    if row.code:
        assert len(lines) == 1 and row.message in lines[0], err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]  # nothing outside the folder
    left = _files(work) - before
    assert left <= set(row.leaves), left  # nothing but what the row allows
    for name in left:  # and that readable
        if name.endswith(".h5"):
            assert main(["summary", name]) == 0, capsys.readouterr().err


# --- interrupted runs, by a Ctrl-C injected in a phase (KeyboardInterrupt, as the terminal raises it)

def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_plan_interrupted_in_its_sensitivity_phase_resumes(tmp_path, monkeypatch, capsys):
    """Ctrl-C after the Monte Carlo: no plan.h5 without its plan; --resume skips the Monte Carlo and finishes."""
    import gtoattitude.firing.planning as planning
    from gtoattitude.firing.plan_file import load_plan

    monkeypatch.chdir(tmp_path)
    argv = PLAN[:-3] + ["--sensitivity-samples", "16", "--quiet"]
    assert main(argv + ["-o", "whole.h5"]) == 0  # the same plan, not interrupted
    real = planning.sensitivity
    monkeypatch.setattr(planning, "sensitivity", _interrupt)
    capsys.readouterr()
    assert main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 of 1 blocks are saved in marecs-a-plan.h5.partial; run the same command with --resume" \
        in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marecs-a-plan.h5.partial", "whole.h5"]
    calls = []
    monkeypatch.setattr(planning, "sensitivity", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr("gtoattitude.montecarlo.runner.RunFileWriter.write", _refuse_chunk)  # its Monte Carlo is done
    assert main(argv + ["--resume"]) == 0 and calls == [1]
    resumed, whole = load_plan("marecs-a-plan.h5"), load_plan("whole.h5")
    np.testing.assert_array_equal(resumed.stats.covariance, whole.stats.covariance)
    assert [(r.name, r.variance_fraction) for r in resumed.sensitivity] == \
        [(r.name, r.variance_fraction) for r in whole.sensitivity]


def _refuse_chunk(*args, **kwargs):
    raise AssertionError("a Monte Carlo block was written again")


def test_plan_interrupted_in_its_monte_carlo_keeps_the_plan_it_overwrites(tmp_path, monkeypatch, capsys):
    """Ctrl-C before the Monte Carlo finishes leaves the plan.h5 that --overwrite would replace as it was."""
    monkeypatch.chdir(tmp_path)
    assert main(PLAN) == 0
    before = Path("marecs-a-plan.h5").read_bytes()
    monkeypatch.setattr("gtoattitude.montecarlo.runner.compute_chunk", _interrupt)
    assert main(PLAN + ["--overwrite", "--seed", "5"]) == 130
    assert Path("marecs-a-plan.h5").read_bytes() == before
    assert main(["summary", "marecs-a-plan.h5"]) == 0


def test_write_measurements_interrupted_leaves_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C between writing the telemetry and moving it into place: no tm.csv, no temporary, no dir.part."""
    import gtoattitude.store.paths as paths

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(paths, "default_file_mode", _interrupt)  # called after the write, before os.replace
    assert main(["batch", "marecs-a-ses", "--seed", "2", "--write-measurements", "tm.csv", "--overwrite"]) == 130
    assert "Traceback" not in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
