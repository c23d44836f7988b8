"""Tests of quatanim/io/atomic.py: outputs are written whole or not at all.

Each failure case checks the three promises of the hardening issue: the error
names the path (``<path>: cannot write: <what>; <expected>``), an existing
output is byte-for-byte unchanged, and no temporary file is left beside it.
"""

from __future__ import annotations

import errno
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import threading

import pytest

from quatanim.errors import OutputError
from quatanim.io import atomic
from quatanim.io.atomic import open_output, write_bytes

OLD = b"old output, must survive\n"


def leftovers(directory) -> list[str]:
    """Temporary files open_output may have left in ``directory``."""
    return sorted(name for name in os.listdir(directory) if name.endswith(atomic.TEMPORARY_SUFFIX))


@pytest.fixture
def existing(tmp_path):
    path = tmp_path / "out.csv"
    path.write_bytes(OLD)
    os.chmod(path, 0o640)
    return path


# --- success ---------------------------------------------------------------------------------


def test_new_file_written_with_umask_mode(tmp_path):
    path = tmp_path / "new.csv"
    with open_output(str(path), "w") as stream:
        stream.write("time,w\n0,1\n")
    assert path.read_bytes() == b"time,w\n0,1\n"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert leftovers(tmp_path) == []


def test_existing_file_replaced_keeping_its_mode(existing):
    inode = existing.stat().st_ino
    write_bytes(str(existing), b"new\n")
    assert existing.read_bytes() == b"new\n"
    assert stat.S_IMODE(existing.stat().st_mode) == 0o640
    assert existing.stat().st_ino != inode, "expected a rename of a new file, not an in-place rewrite"
    assert leftovers(existing.parent) == []


def test_text_mode_writes_utf8_and_lf(tmp_path):
    path = tmp_path / "t.csv"
    with open_output(str(path), "w") as stream:
        stream.write("node\nbr\u00e4nd\n")
    assert path.read_bytes() == "node\nbr\u00e4nd\n".encode("utf-8")


def test_symlink_target_replaced_and_link_kept(tmp_path):
    real = tmp_path / "real.csv"
    real.write_bytes(OLD)
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    write_bytes(str(link), b"new\n")
    assert link.is_symlink()
    assert real.read_bytes() == b"new\n"
    assert leftovers(tmp_path) == []


def test_long_file_name(tmp_path):
    path = tmp_path / ("k" * 250 + ".csv")
    write_bytes(str(path), b"x")
    assert path.read_bytes() == b"x"
    assert leftovers(tmp_path) == []


def test_dev_null_written_directly():
    with open_output(os.devnull, "w") as stream:
        stream.write("discarded\n")


def test_fifo_written_directly(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(open(fifo, "rb").read()))
    reader.start()
    write_bytes(str(fifo), b"through the pipe\n")
    reader.join(10)
    assert received == [b"through the pipe\n"]
    assert sorted(os.listdir(tmp_path)) == ["pipe"], "a pipe is written directly, not renamed over"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dash_is_stdout(capfdbinary):
    with open_output("-", "wb") as stream:
        stream.write(b"to stdout\n")
    assert capfdbinary.readouterr().out == b"to stdout\n"


def test_unknown_mode_is_a_programming_error(tmp_path):
    with pytest.raises(ValueError, match="mode"):
        with open_output(str(tmp_path / "x"), "a"):
            pass


# --- failures leave everything as it was -------------------------------------------------------


@pytest.mark.parametrize("exception", [ValueError("bad data while writing"), KeyboardInterrupt()])
def test_exception_while_writing_keeps_existing_output(existing, exception):
    with pytest.raises(type(exception)):
        with open_output(str(existing), "wb") as stream:
            stream.write(b"half of the new ")
            stream.flush()
            raise exception
    assert existing.read_bytes() == OLD
    assert stat.S_IMODE(existing.stat().st_mode) == 0o640
    assert leftovers(existing.parent) == []


def test_base_exception_from_a_signal_handler_keeps_existing_output(existing):
    class Terminated(BaseException):
        pass

    with pytest.raises(Terminated):
        with open_output(str(existing), "w") as stream:
            stream.write("partial")
            raise Terminated()
    assert existing.read_bytes() == OLD
    assert leftovers(existing.parent) == []


def test_new_output_not_created_on_failure(tmp_path):
    with pytest.raises(RuntimeError):
        with open_output(str(tmp_path / "never.csv"), "w") as stream:
            stream.write("x")
            raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_missing_directory_names_path(tmp_path):
    path = os.path.join(str(tmp_path), "no", "such", "dir", "out.csv")
    with pytest.raises(OutputError) as caught:
        with open_output(path, "w"):
            pytest.fail("body must not run")
    assert str(caught.value) == (
        f"{path}: cannot write: directory {os.path.dirname(path)!r} does not exist; expected an existing directory"
    )


def test_relative_missing_directory_message(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError) as caught:
        write_bytes("out/walk.csv", b"x")
    assert str(caught.value) == (
        "out/walk.csv: cannot write: directory 'out' does not exist; expected an existing directory"
    )


def test_directory_target(tmp_path):
    with pytest.raises(OutputError) as caught:
        write_bytes(str(tmp_path), b"x")
    assert str(caught.value) == f"{tmp_path}: cannot write: is a directory; expected a file path"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("mode", ["w", "wb"])
def test_dev_full(mode):
    data = "x" * 100 if mode == "w" else b"x" * 100
    with pytest.raises(OutputError) as caught:
        with open_output("/dev/full", mode) as stream:
            stream.write(data)
    assert str(caught.value) == (
        "/dev/full: cannot write: no space left on device; expected a device with enough free space"
    )


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_dev_full_keeps_the_body_exception():
    """A failure of the body is reported, not the device error of closing afterwards."""
    with pytest.raises(LookupError):
        with open_output("/dev/full", "w") as stream:
            stream.write("x" * 10)
            raise LookupError("the real problem")


def test_disk_full_on_regular_file(existing, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic.os, "fsync", full)
    with pytest.raises(OutputError) as caught:
        write_bytes(str(existing), b"new data")
    assert str(caught.value) == (
        f"{existing}: cannot write: no space left on device; expected a device with enough free space"
    )
    assert existing.read_bytes() == OLD
    assert leftovers(existing.parent) == []


def test_permission_denied_message(existing, monkeypatch):
    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))

    monkeypatch.setattr(atomic, "_create_temporary", denied)
    with pytest.raises(OutputError) as caught:
        write_bytes(str(existing), b"new")
    assert str(caught.value) == (
        f"{existing}: cannot write: permission denied; expected a directory and file you may write"
    )
    assert existing.read_bytes() == OLD


def test_rename_failure_removes_temporary(existing, monkeypatch):
    def refuse(source, target):
        raise PermissionError(errno.EPERM, os.strerror(errno.EPERM))

    monkeypatch.setattr(atomic.os, "replace", refuse)
    with pytest.raises(OutputError, match="operation not permitted"):
        write_bytes(str(existing), b"new")
    assert existing.read_bytes() == OLD
    assert leftovers(existing.parent) == []


def _child(code: str, *, preexec=None, prefix=()) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*prefix, sys.executable, "-c", code], capture_output=True, text=True, timeout=60, preexec_fn=preexec
    )


def test_real_permission_denied(tmp_path):
    """A read-only directory, enforced for real (root loses CAP_DAC_OVERRIDE through setpriv)."""
    directory = tmp_path / "readonly"
    directory.mkdir()
    target = directory / "out.csv"
    target.write_bytes(OLD)
    directory.chmod(0o555)
    prefix = ()
    if os.geteuid() == 0:
        if not shutil.which("setpriv"):
            pytest.skip("running as root without setpriv: permissions are not enforced")
        prefix = ("setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner,-linux_immutable")
    code = (
        "from quatanim.io.atomic import write_bytes\n"
        "from quatanim.errors import OutputError\n"
        f"try:\n    write_bytes({str(target)!r}, b'new')\n"
        "except OutputError as e:\n    print(e)\n"
    )
    try:
        result = _child(code, prefix=prefix)
    finally:
        directory.chmod(0o755)
    assert result.stdout.strip() == (
        f"{target}: cannot write: permission denied; expected a directory and file you may write"
    ), result.stderr
    assert target.read_bytes() == OLD
    assert leftovers(directory) == []


def test_file_size_limit_mid_write(existing):
    """A write failing half way (RLIMIT_FSIZE, EFBIG) leaves the old output and no temporary file."""

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    code = (
        "from quatanim.io.atomic import open_output\n"
        "from quatanim.errors import OutputError\n"
        "try:\n"
        f"    with open_output({str(existing)!r}, 'wb') as s:\n"
        "        for _ in range(100):\n            s.write(b'y' * 1000)\n"
        "except OutputError as e:\n    print(e)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, preexec_fn=limit,
        restore_signals=False,
    )
    assert result.stdout.strip() == (
        f"{existing}: cannot write: file too large; expected room for the output within the file size limit"
    ), result.stderr
    assert existing.read_bytes() == OLD
    assert leftovers(existing.parent) == []


# --- output is the input -----------------------------------------------------------------------


@pytest.mark.parametrize("how", ["same path", "hard link", "symbolic link", "other spelling"])
def test_output_is_input_refused(tmp_path, how):
    source = tmp_path / "walk.csv"
    source.write_bytes(OLD)
    if how == "same path":
        output = str(source)
    elif how == "hard link":
        output = str(tmp_path / "hard.csv")
        os.link(source, output)
    elif how == "symbolic link":
        output = str(tmp_path / "soft.csv")
        os.symlink(source, output)
    else:
        output = os.path.join(str(tmp_path), ".", "walk.csv")
    with pytest.raises(OutputError) as caught:
        write_bytes(output, b"new", inputs=[str(source)])
    assert str(caught.value) == (
        f"{output}: output is the input file {str(source)!r}; expected a different output path, "
        "or --overwrite to replace the input"
    )
    assert source.read_bytes() == OLD
    assert leftovers(tmp_path) == []


def test_overwrite_goes_through_a_temporary_file(tmp_path):
    source = tmp_path / "walk.csv"
    source.write_bytes(OLD)
    inode = source.stat().st_ino
    write_bytes(str(source), b"new", inputs=[str(source)], overwrite=True)
    assert source.read_bytes() == b"new"
    assert source.stat().st_ino != inode


def test_overwrite_through_hard_link_leaves_other_name_intact(tmp_path):
    source = tmp_path / "walk.csv"
    source.write_bytes(OLD)
    link = tmp_path / "hard.csv"
    os.link(source, link)
    write_bytes(str(link), b"new", inputs=[str(source)], overwrite=True)
    assert link.read_bytes() == b"new"
    assert source.read_bytes() == OLD, "the input (its other name) must never be modified"


def test_input_dash_and_unrelated_inputs_allowed(tmp_path):
    other = tmp_path / "other.csv"
    other.write_bytes(OLD)
    write_bytes(str(tmp_path / "out.csv"), b"new", inputs=["-", str(other), str(tmp_path / "missing.csv")])
    assert (tmp_path / "out.csv").read_bytes() == b"new"


# --- signals -----------------------------------------------------------------------------------


def test_signals_deferred_while_creating_the_temporary_file():
    """SIGTERM sent during the blocked section is raised only once the section ends."""

    class Caught(BaseException):
        pass

    def handler(signum, frame):
        raise Caught()

    previous = signal.signal(signal.SIGTERM, handler)
    reached_end_of_block = False
    try:
        with pytest.raises(Caught):
            with atomic._signals_deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):  # bytecodes run: a pending Python handler would fire here
                    pass
                reached_end_of_block = True
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert reached_end_of_block


def test_parent_is_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_bytes(b"")
    with pytest.raises(OutputError) as caught:
        write_bytes("afile/out.csv", b"x")
    assert str(caught.value) == "afile/out.csv: cannot write: 'afile' is not a directory; expected an existing directory"


def test_numpy_save_failure_keeps_its_errno(existing):
    """np.save into the stream fails with the real reason (not tofile's errno-less message)."""
    import numpy as np

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    code = (
        "import numpy as np\n"
        "from quatanim.io.atomic import open_output\n"
        "from quatanim.errors import OutputError\n"
        "try:\n"
        f"    with open_output({str(existing)!r}, 'wb') as s:\n"
        "        np.save(s, np.zeros((1000, 4)))\n"
        "except OutputError as e:\n    print(e)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                            preexec_fn=limit, restore_signals=False)
    assert result.stdout.strip() == (
        f"{existing}: cannot write: file too large; expected room for the output within the file size limit"
    ), result.stderr
    assert existing.read_bytes() == OLD
    assert leftovers(existing.parent) == []
    assert np is not None


def test_binary_stream_round_trips_numpy(tmp_path):
    import numpy as np

    array = np.arange(12.0).reshape(3, 4)
    with open_output(str(tmp_path / "a.npy"), "wb") as stream:
        np.save(stream, array)
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), array)
