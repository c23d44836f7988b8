"""quatanim.batch: discovery, output planning, the manifest, the report, and --jobs equivalence.

References: each batch output is compared byte for byte with the output of the one-file command
(``quatanim resample IN -o OUT``, tested against scipy in test_cli_resample.py); manifest decisions
are checked against what was changed on disk; hashes against hashlib computed here.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import warnings
from pathlib import Path

import pytest

from quatanim import batch
from quatanim.batch import inputs as discovery
from quatanim.batch.manifest import HASHES_NAME, MANIFEST_NAME, ManifestWarning
from quatanim.errors import InputError

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
BAD = Path(__file__).resolve().parent / "bad_inputs"


def make_tree(root: Path) -> Path:
    """assets/ with nested directories, a hidden file, a file quatanim does not read, and a glTF with a .bin."""
    assets = root / "assets"
    (assets / "walk" / "slow").mkdir(parents=True)
    (assets / ".hidden").mkdir()
    shutil.copy(SAMPLES / "rig.csv", assets / "rig.csv")
    shutil.copy(SAMPLES / "walk_cycle.csv", assets / "walk" / "cycle.csv")
    shutil.copy(SAMPLES / "spinning_top.csv", assets / "walk" / "slow" / "top.csv")
    shutil.copy(SAMPLES / "rig.glb", assets / "walk" / "rig.glb")
    shutil.copy(SAMPLES / "walk.bvh", assets / "mocap.BVH")
    shutil.copy(SAMPLES / "interpolations.gltf", assets / "interpolations.gltf")
    shutil.copy(SAMPLES / "interpolations.bin", assets / "interpolations.bin")
    shutil.copy(SAMPLES / "rig.csv", assets / ".hidden" / "skipped.csv")
    shutil.copy(SAMPLES / "rig.csv", assets / ".skipped.csv")
    (assets / "notes.txt").write_text("not keyframes\n")
    return assets


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def snapshot(directory: Path) -> dict:
    """Every file's bytes, but the hash cache (its file times and absolute paths differ from run to run)."""
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and p.name != HASHES_NAME}


def records(result) -> list:
    """Report records without the timings (the only thing allowed to differ between runs)."""
    return [{k: v for k, v in r.as_dict().items() if k != "seconds"} for r in result.results]


# --------------------------------------------------------------------------- discovery and planning


def test_discover_recursive_sorted_skips_hidden_and_foreign(tmp_path):
    assets = make_tree(tmp_path)
    found = [job.relative for job in discovery.discover([assets])]
    assert found == ["interpolations.gltf", "mocap.BVH", "rig.csv", os.path.join("walk", "cycle.csv"),
                     os.path.join("walk", "rig.glb"), os.path.join("walk", "slow", "top.csv")]
    assert [job.index for job in discovery.discover([assets, SAMPLES / "rig.csv"])] == list(range(7))


def test_discover_skips_the_output_directory_inside_an_input(tmp_path):
    assets = make_tree(tmp_path)
    batch.run([assets], "resample", {"fps": 10}, out_dir=assets / "out", jobs=1)
    again = batch.plan([assets], "resample", out_dir=assets / "out")
    assert all("out" not in Path(job.relative).parts for job in again)
    assert len(again) == 6


def test_directory_without_readable_files_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="no file quatanim reads"):
        batch.plan([tmp_path / "empty"], "resample", out_dir=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_outputs_mirror_relative_paths_with_the_format_suffix(tmp_path):
    assets = make_tree(tmp_path)
    jobs = batch.plan([assets], "resample", out_dir=str(tmp_path / "out"))
    outputs = {job.relative: os.path.relpath(job.output, tmp_path / "out") for job in jobs}
    assert outputs == {"interpolations.gltf": "interpolations.gltf", "mocap.BVH": "mocap.csv", "rig.csv": "rig.csv",
                       os.path.join("walk", "cycle.csv"): os.path.join("walk", "cycle.csv"),
                       os.path.join("walk", "rig.glb"): os.path.join("walk", "rig.glb"),
                       os.path.join("walk", "slow", "top.csv"): os.path.join("walk", "slow", "top.csv")}
    as_npy = batch.plan([assets], "resample", out_dir=str(tmp_path / "out"), format="npy")
    assert {Path(job.output).suffix for job in as_npy} == {".npy"}
    converted = batch.plan([assets], "convert", out_dir=str(tmp_path / "out"))
    assert {Path(job.output).suffix for job in converted} == {".csv"}


def test_colliding_outputs_are_refused_before_anything_runs(tmp_path):
    assets = make_tree(tmp_path)
    with pytest.raises(batch.BatchUsageError, match="would both write"):
        batch.plan([assets / "rig.csv", SAMPLES / "rig.csv"], "resample", out_dir=tmp_path / "out")
    # walk/rig.glb and rig.csv both become rig.npy only when they share a directory: here they do not
    batch.plan([assets], "resample", out_dir=tmp_path / "out", format="npy")
    (assets / "rig.glb").write_bytes((SAMPLES / "rig.glb").read_bytes())
    with pytest.raises(batch.BatchUsageError, match="rig.csv and .*rig.glb would both write"):
        batch.plan([assets], "resample", out_dir=tmp_path / "out", format="npy")
    assert not (tmp_path / "out").exists()


def test_output_over_an_input_and_out_dir_that_is_a_file_are_refused(tmp_path):
    assets = make_tree(tmp_path)
    before = snapshot(assets)
    with pytest.raises(batch.BatchUsageError, match="would replace its own input"):
        batch.run([assets], "resample", {"fps": 10}, out_dir=assets)
    (tmp_path / "file").write_text("x")
    with pytest.raises(batch.BatchUsageError, match="is an existing file"):
        batch.run([assets], "resample", {"fps": 10}, out_dir=tmp_path / "file")
    assert snapshot(assets) == before


# --------------------------------------------------------------------------- results


def test_batch_outputs_equal_one_file_runs(tmp_path, run_cli):
    assets = make_tree(tmp_path)
    result = batch.run([assets], "resample", {"fps": 24, "method": "squad"}, out_dir=tmp_path / "out", jobs=1)
    assert result.summary() == "6 written, 0 up to date, 0 failed"
    for job in result.results:
        single = tmp_path / ("single" + Path(job.output).suffix)
        assert run_cli(["resample", job.input, "--fps", "24", "--method", "squad", "-o", single, "-q"]).status == 0
        assert Path(job.output).read_bytes() == single.read_bytes(), job.input


def test_jobs_2_gives_the_same_outputs_report_and_manifest_as_jobs_1(tmp_path):
    assets = make_tree(tmp_path)
    shutil.copy(BAD / "csv_nan_in_w.csv", assets / "walk" / "bad.csv")
    results = {}
    for jobs in (1, 2):
        out = tmp_path / f"out{jobs}"
        results[jobs] = batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=jobs, executor="processes"
                                  if jobs > 1 else "inline", report=tmp_path / f"report{jobs}.json")
    def relative(rows, out):
        return [{**row, "output": os.path.relpath(row["output"], out)} for row in rows]

    assert relative(records(results[1]), tmp_path / "out1") == relative(records(results[2]), tmp_path / "out2")
    assert snapshot(tmp_path / "out1") == snapshot(tmp_path / "out2")
    reports = [json.loads((tmp_path / f"report{jobs}.json").read_text()) for jobs in (1, 2)]
    for jobs, report in zip((1, 2), reports):
        for record in report["files"]:
            del record["seconds"]
        report["files"] = relative(report["files"], tmp_path / f"out{jobs}")
    assert reports[0] == reports[1]
    assert [r["status"] for r in reports[0]["files"]].count("failed") == 1


def test_report_records(tmp_path):
    assets = make_tree(tmp_path)
    shutil.copy(BAD / "csv_nan_in_w.csv", assets / "bad.csv")
    result = batch.run([assets], "resample", {"fps": 10}, out_dir=tmp_path / "out", jobs=1,
                       report=tmp_path / "report.json")
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["summary"] == {"written": 6, "up-to-date": 0, "failed": 1, "not_started": 0}
    by_input = {Path(r["input"]).name: r for r in report["files"]}
    assert list(by_input) == ["bad.csv", "interpolations.gltf", "mocap.BVH", "rig.csv", "cycle.csv", "rig.glb",
                              "top.csv"]
    bad = by_input["bad.csv"]
    assert bad["status"] == "failed" and bad["error"].startswith(f"{assets / 'bad.csv'}:3: column 'w'")
    assert not Path(bad["output"]).exists()
    cycle = by_input["cycle.csv"]
    # walk_cycle.csv: one track of 9 keys over 0..1.1 s; 10 fps -> frames 0, 0.1, ..., 1.1
    assert (cycle["status"], cycle["tracks"], cycle["keys_in"], cycle["frames_out"], cycle["error"]) == \
        ("written", 1, 9, 12, None)
    assert cycle["seconds"] >= 0 and cycle["warnings"] == []
    assert set(cycle) >= {"input", "output", "status", "error", "seconds", "tracks", "keys_in", "frames_out",
                          "warnings"}
    assert not result.ok


def test_warnings_are_recorded_per_file_and_strict_fails_the_file(tmp_path):
    source = tmp_path / "off_unit.csv"  # key 0 is 0.2% longer than unit: renormalised with a warning
    source.write_text("time,w,x,y,z\n0,1.002,0,0,0\n1,0.7071068,0.7071068,0,0\n")
    out = tmp_path / "out"
    result = batch.run([source, SAMPLES / "rig.csv"], "resample", {"fps": 10}, out_dir=out)
    warned = result.results[0]
    assert warned.status == "written" and len(warned.warnings) == 1
    assert warned.warnings[0].startswith(f"{source}:2: 1 key with |q| off 1")
    assert result.results[1].warnings == []
    strict = batch.run([source], "resample", {"fps": 10}, out_dir=tmp_path / "strict", strict=True)
    assert strict.results[0].status == "failed" and "expected unit quaternions" in strict.results[0].error
    assert not (tmp_path / "strict" / "off_unit.csv").exists()


def test_fail_fast_starts_nothing_after_the_first_failure(tmp_path):
    directory = tmp_path / "in"
    directory.mkdir()
    shutil.copy(SAMPLES / "rig.csv", directory / "a.csv")
    shutil.copy(BAD / "csv_nan_in_w.csv", directory / "b.csv")
    shutil.copy(SAMPLES / "rig.csv", directory / "c.csv")
    result = batch.run([directory], "resample", {"fps": 10}, out_dir=tmp_path / "out", fail_fast=True, jobs=1)
    assert [r.status for r in result.results] == ["written", "failed"]
    assert result.summary() == "1 written, 0 up to date, 1 failed, 1 not started"
    assert not (tmp_path / "out" / "c.csv").exists()


# --------------------------------------------------------------------------- the manifest


def _manifest(out: Path) -> dict:
    return json.loads((out / MANIFEST_NAME).read_text())


def test_second_run_skips_up_to_date_outputs_and_redoes_changed_ones(tmp_path, monkeypatch):
    assets = make_tree(tmp_path)
    out = tmp_path / "out"
    options = {"fps": 30}

    def statuses(**kwargs):
        result = batch.run([assets], "resample", kwargs.pop("options", options), out_dir=out, jobs=1, **kwargs)
        return {Path(r.input).name: r.status for r in result.results}

    first = statuses()
    assert set(first.values()) == {"written"}
    entries = _manifest(out)["outputs"]
    assert entries["walk/cycle.csv"]["input_sha256"] == sha256(assets / "walk" / "cycle.csv")
    assert entries["walk/cycle.csv"]["output_sha256"] == sha256(out / "walk" / "cycle.csv")
    assert set(statuses().values()) == {"up-to-date"}

    # input bytes changed (a key appended): that file only is redone
    (assets / "walk" / "cycle.csv").write_text((assets / "walk" / "cycle.csv").read_text() + "3.6,1,0,0,0\n")
    changed = statuses()
    assert changed.pop("cycle.csv") == "written" and set(changed.values()) == {"up-to-date"}

    # a .gltf's external buffer is part of its input
    with open(assets / "interpolations.bin", "r+b") as stream:
        stream.seek(0, os.SEEK_END)
        stream.write(b"\0" * 4)  # bytes past every bufferView: the output is the same, the input is not
    changed = statuses()
    assert changed.pop("interpolations.gltf") == "written" and set(changed.values()) == {"up-to-date"}
    assert _manifest(out)["outputs"]["interpolations.gltf"]["resources"] == {
        str(assets / "interpolations.bin"): sha256(assets / "interpolations.bin")}

    # output removed, output edited
    (out / "walk" / "rig.glb").unlink()
    with open(out / "rig.csv", "a") as stream:
        stream.write("\n")
    changed = statuses()
    assert (changed.pop("rig.glb"), changed.pop("rig.csv")) == ("written", "written")
    assert set(changed.values()) == {"up-to-date"}

    # options that change the result, and quatanim's version
    assert set(statuses(options={"fps": 24}).values()) == {"written"}
    assert set(statuses(options={"fps": 24}).values()) == {"up-to-date"}
    monkeypatch.setattr("quatanim.batch.runner.__version__", "999.0")
    assert set(statuses(options={"fps": 24}).values()) == {"written"}
    assert set(statuses(options={"fps": 24}, force=True).values()) == {"written"}


def _hash_cache(out: Path) -> dict:
    return json.loads((out / HASHES_NAME).read_text())["files"]


def _count_hashing(monkeypatch) -> list:
    """Paths quatanim reads to hash, from now on."""
    from quatanim.batch import manifest

    hashed, real = [], manifest.fingerprint
    monkeypatch.setattr(manifest, "fingerprint", lambda path: (hashed.append(Path(path).name), real(path))[1])
    return hashed


def _age_the_cache(out: Path) -> None:
    """Move the cache file's time past every file's (as when the next run comes a clock tick or more later)."""
    later = time.time() + 10
    os.utime(out / HASHES_NAME, (later, later))


def test_hash_cache_holds_each_files_sha256_and_stat(tmp_path):
    assets = make_tree(tmp_path)
    out = tmp_path / "out"
    batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=1)
    cache = _hash_cache(out)
    named = [path for entry in _manifest(out)["outputs"].values() for path in [entry["input"], *entry["resources"]]]
    named += [str(out / key) for key in _manifest(out)["outputs"]]
    assert sorted(cache) == sorted(os.path.abspath(path) for path in named)
    for path, (size, mtime_ns, digest) in cache.items():
        status = os.stat(path)
        assert (size, mtime_ns, digest) == (status.st_size, status.st_mtime_ns, sha256(Path(path)))


def test_hash_cache_forgets_files_the_manifest_no_longer_names(tmp_path):
    assets = make_tree(tmp_path)
    out = tmp_path / "out"
    batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=1)
    assert str(assets / "walk" / "cycle.csv") in _hash_cache(out)
    shutil.copy(BAD / "csv_nan_in_w.csv", assets / "walk" / "cycle.csv")  # fails now: its entry is forgotten
    batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=1)
    cache, entries = _hash_cache(out), _manifest(out)["outputs"]
    assert "walk/cycle.csv" not in entries and str(assets / "walk" / "cycle.csv") not in cache
    named = {os.path.abspath(p) for key, e in entries.items() for p in (e["input"], out / key, *e["resources"])}
    assert set(cache) == named


def test_second_run_reads_no_file_whose_size_and_time_are_unchanged(tmp_path, monkeypatch):
    assets = make_tree(tmp_path)
    out = tmp_path / "out"

    def statuses():
        return {Path(r.input).name: r.status for r in batch.run([assets], "resample", {"fps": 30}, out_dir=out,
                                                                  jobs=1).results}

    statuses()
    _age_the_cache(out)
    hashed = _count_hashing(monkeypatch)
    assert set(statuses().values()) == {"up-to-date"}
    assert hashed == []

    # same size, new time, other bytes: read, found changed, redone
    cycle = assets / "walk" / "cycle.csv"
    text = cycle.read_text()
    cycle.write_text(text.replace("0.5", "0.6", 1))
    assert len(cycle.read_text()) == len(text) and cycle.read_text() != text
    changed = statuses()
    assert changed.pop("cycle.csv") == "written" and set(changed.values()) == {"up-to-date"}
    assert "cycle.csv" in hashed

    # touched only: read once, still up to date, and its new time is cached
    _age_the_cache(out)
    later = time.time() + 5
    os.utime(assets / "walk" / "rig.glb", (later, later))
    hashed.clear()
    assert set(statuses().values()) == {"up-to-date"}
    assert hashed == ["rig.glb"]
    _age_the_cache(out)
    hashed.clear()
    assert set(statuses().values()) == {"up-to-date"} and hashed == []


def test_a_file_as_new_as_the_cache_is_read_again(tmp_path, monkeypatch):
    """git's racy case: an edit in the clock tick the cache was written keeps size and time, so time is not trusted."""
    source = tmp_path / "walk.csv"
    shutil.copy(SAMPLES / "walk_cycle.csv", source)
    out = tmp_path / "out"
    batch.run([source], "resample", {"fps": 30}, out_dir=out)
    status = os.stat(source)
    text = source.read_text()
    source.write_text(text.replace("0.5", "0.6", 1))  # same size; then its time is put back as it was
    os.utime(source, ns=(status.st_atime_ns, status.st_mtime_ns))
    cache_time = status.st_mtime_ns  # the cache written in the same tick as the file
    os.utime(out / HASHES_NAME, ns=(cache_time, cache_time))
    assert batch.run([source], "resample", {"fps": 30}, out_dir=out).results[0].status == "written"


@pytest.mark.parametrize("content", [None, b"{not json", b'{"format": "quatanim-hashes", "version": 7}'])
def test_missing_or_unusable_hash_cache_only_costs_the_hashing(tmp_path, monkeypatch, content):
    out = tmp_path / "out"
    batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=out)
    if content is None:
        (out / HASHES_NAME).unlink()
    else:
        (out / HASHES_NAME).write_bytes(content)
    hashed = _count_hashing(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=out).results[0].status == "up-to-date"
    assert sorted(hashed) == ["rig.csv", "rig.csv"]  # the input and the output (both named rig.csv)
    assert len(_hash_cache(out)) == 2


def test_up_to_date_records_keep_their_counts(tmp_path):
    out = tmp_path / "out"
    first = batch.run([SAMPLES / "rig.csv", SAMPLES / "walk_cycle.csv"], "resample", {"fps": 30}, out_dir=out)
    second = batch.run([SAMPLES / "rig.csv", SAMPLES / "walk_cycle.csv"], "resample", {"fps": 30}, out_dir=out)
    for a, b in zip(first.results, second.results):
        assert (b.status, b.seconds) == ("up-to-date", 0.0)
        assert (a.tracks, a.keys_in, a.frames_out) == (b.tracks, b.keys_in, b.frames_out)


@pytest.mark.parametrize("content", [b"{not json", b'{"format": "someone-else", "outputs": {}}', b"\xff\xfe",
                                     b'{"format": "quatanim-manifest", "version": 99, "outputs": {}}'])
def test_corrupt_or_foreign_manifest_warns_and_is_rebuilt(tmp_path, content):
    out = tmp_path / "out"
    batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=out)
    (out / MANIFEST_NAME).write_bytes(content)
    with pytest.warns(ManifestWarning, match="rebuilding it"):
        result = batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=out)
    assert result.results[0].status == "written"
    assert _manifest(out)["format"] == "quatanim-manifest"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=out).results[0].status == "up-to-date"


def test_interrupted_run_leaves_a_manifest_right_about_what_it_names(tmp_path):
    assets = make_tree(tmp_path)
    out = tmp_path / "out"
    seen = []

    def interrupt(result):
        seen.append(result)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=1, on_result=interrupt)
    entries = _manifest(out)["outputs"]
    assert len(entries) == 3
    for relative, entry in entries.items():
        assert entry["output_sha256"] == sha256(out / relative)
    assert not [p for p in out.rglob("*.tmp")]
    result = batch.run([assets], "resample", {"fps": 30}, out_dir=out, jobs=1)
    assert [r.status for r in result.results] == ["up-to-date"] * 3 + ["written"] * 3


def test_inputs_are_never_modified(tmp_path):
    assets = make_tree(tmp_path)
    before = snapshot(assets)
    batch.run([assets], "resample", {"fps": 30}, out_dir=tmp_path / "out", jobs=2, executor="processes")
    batch.run([assets], "reduce", {"tolerance": 0.01}, out_dir=tmp_path / "small")
    assert snapshot(assets) == before


# --------------------------------------------------------------------------- other commands


def test_reduce_and_convert_batches(tmp_path, run_cli):
    out = tmp_path / "small"
    result = batch.run([SAMPLES / "rig.glb", SAMPLES / "walk_cycle.csv"], "reduce", {"tolerance": 0.002},
                       out_dir=out)
    assert [r.status for r in result.results] == ["written", "written"]
    glb = result.results[0]
    assert glb.keys_out <= glb.keys_in and glb.as_dict()["reduce"]["keys_after"] == glb.keys_out
    single = tmp_path / "single.glb"
    assert run_cli(["reduce", SAMPLES / "rig.glb", "--tolerance", "0.002rad", "-o", single, "-q"]).status == 0
    assert (out / "rig.glb").read_bytes() == single.read_bytes()

    converted = batch.run([SAMPLES / "rig.csv", SAMPLES / "walk.bvh"], "convert",
                          {"conversion": "quat-to-euler", "order": "ZYX", "degrees": True, "continuous": True},
                          out_dir=tmp_path / "angles")
    assert [Path(r.output).name for r in converted.results] == ["rig.csv", "walk.csv"]
    single = tmp_path / "single.csv"
    assert run_cli(["convert", "quat-to-euler", SAMPLES / "walk.bvh", "--order", "ZYX", "-o", single]).status == 0
    assert (tmp_path / "angles" / "walk.csv").read_bytes() == single.read_bytes()


def test_check_and_inspect_batches_write_nothing(tmp_path):
    checked = batch.run([SAMPLES], "check", {"max_step": 3.141592653589793})
    names = [Path(r.input).name for r in checked.results]
    assert names == sorted(names, key=lambda n: n) and "spinning_top.csv" in names
    top = checked.results[names.index("spinning_top.csv")]
    assert [f["code"] for f in top.data["findings"]] == ["HEMISPHERE_FLIP"] and not top.data["bad"]
    inspected = batch.run([SAMPLES / "rig.glb", SAMPLES / "walk.bvh"], "inspect", {"unit_tolerance": 1e-3}, jobs=2,
                          executor="processes")
    assert [r.data["summary"]["format"] for r in inspected.results] == ["glb", "bvh"]


def test_worker_processes_fork_from_frozen_objects_and_the_freeze_is_undone(tmp_path):
    """Before forking, objects are frozen (so the workers' garbage collections do not copy the shared
    pages); after the run the caller's garbage collector is as it was."""
    import gc
    import multiprocessing

    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    assets = make_tree(tmp_path)
    assert gc.get_freeze_count() == 0
    during = []
    result = batch.run([assets], "resample", {"fps": 30}, out_dir=tmp_path / "out", jobs=2, executor="processes",
                       on_result=lambda r: during.append(gc.get_freeze_count()))
    assert result.summary() == "6 written, 0 up to date, 0 failed"
    assert during and min(during) > 0
    assert gc.get_freeze_count() == 0
