"""The manifest: what produced each output of an ``--out-dir``, so that a later run can skip it.

One JSON file, :data:`MANIFEST_NAME`, in the output directory::

    {"format": "quatanim-manifest", "version": 1,
     "outputs": {"walk/idle.glb": {"input": "assets/walk/idle.glb", "input_sha256": "…",
                                   "options": {…}, "quatanim": "0.1.0", "output_sha256": "…",
                                   "record": {"tracks": 3, "keys_in": 150, "frames_out": 61, …}}}}

Keys are output paths relative to the directory. An output is *up to date* when
its entry has the same input bytes (SHA-256), the same bytes of the other files
the reader used (``resources``: a ``.gltf``'s external buffers), the same
options (those that change the result), the same quatanim version, and the
output file still has the recorded SHA-256 (so a removed or edited output is
redone).

Beside it, :data:`HASHES_NAME` caches the SHA-256 of each file it hashed with
that file's size and modification time (ns), so that a later run does not read a
file whose size and time are both unchanged (as make, ninja and git decide). A
file is hashed again when either differs (a ``touch`` alone does not redo an
output: the new time is cached), and when its time is not older than the cache
file itself (written in the same clock tick, an edit in that tick would leave
the time unchanged: git's "racy" case). The cache holds nothing the manifest
needs: removing it only costs the hashing. The manifest itself records only
what the run produced, so it is the same whichever executor produced it.
"""

from __future__ import annotations

import json
import os
import warnings

from ..errors import QuatanimError, QuatanimWarning

MANIFEST_NAME = ".quatanim-manifest.json"
MANIFEST_FORMAT = "quatanim-manifest"
MANIFEST_VERSION = 1
HASHES_NAME = ".quatanim-hashes.json"
HASHES_FORMAT = "quatanim-hashes"
HASHES_VERSION = 1
#: bytes read at a time when hashing
HASH_BLOCK = 1 << 20


class ManifestWarning(QuatanimWarning):
    """The manifest of an output directory was unreadable or foreign and is being rebuilt."""


def fingerprint(path: str) -> tuple[str | None, list | None]:
    """SHA-256 (hex) of the bytes of ``path`` and its ``[size, mtime_ns]``; ``(None, None)`` when unreadable.

    The stat is taken from the open file before it is read, so a later write changes it.
    """
    import hashlib  # loads OpenSSL: only when a file is hashed, not in a run where everything is up to date

    digest = hashlib.sha256()
    try:
        with open(path, "rb") as stream:
            status = os.fstat(stream.fileno())
            while True:
                block = stream.read(HASH_BLOCK)
                if not block:
                    break
                digest.update(block)
    except OSError:
        return None, None
    return digest.hexdigest(), [status.st_size, status.st_mtime_ns]


def _stat(path: str) -> list | None:
    try:
        status = os.stat(path)
    except (OSError, ValueError):
        return None
    return [status.st_size, status.st_mtime_ns]


class HashCache:
    """SHA-256 of files by absolute path, with the ``[size, mtime_ns]`` each was hashed at (see the module)."""

    def __init__(self, path: str):
        self.path = path
        self.files: dict[str, list] = {}
        self.dirty = False
        #: modification time (ns) of the cache file when read: a file's stat at or after it is not trusted
        self.saved_ns: int | None = None
        self._cwd = os.getcwd()

    @classmethod
    def load(cls, path: str) -> "HashCache":
        """Read the cache (empty when missing or unusable: it is only a cache, so without a warning)."""
        cache = cls(path)
        try:
            with open(path, "rb") as stream:
                saved_ns = os.fstat(stream.fileno()).st_mtime_ns
                document = json.loads(stream.read().decode("utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            return cache
        if (isinstance(document, dict) and document.get("format") == HASHES_FORMAT
                and document.get("version") == HASHES_VERSION and isinstance(document.get("files"), dict)):
            cache.files = document["files"]
            cache.saved_ns = saved_ns
        return cache

    def absolute(self, path: str) -> str:
        return os.path.normpath(os.path.join(self._cwd, path))

    def digest(self, path: str) -> str | None:
        """SHA-256 of ``path`` (None when unreadable): the cached one when its stat is unchanged and trusted."""
        key = self.absolute(path)
        known = self.files.get(key)
        if isinstance(known, list) and len(known) == 3 and self.saved_ns is not None:
            current = _stat(path)
            if current is not None and current == known[:2] and current[1] < self.saved_ns:
                return known[2]
        digest, stat = fingerprint(path)
        self.add(path, digest, stat)
        return digest

    def add(self, path: str, digest: str | None, stat: list | None) -> None:
        """Remember that ``path`` had ``digest`` when its stat was ``stat``."""
        key = self.absolute(path)
        if digest is None or stat is None:
            if self.files.pop(key, None) is not None:
                self.dirty = True
            return
        value = [*stat, digest]
        if self.files.get(key) != value:
            self.files[key] = value
            self.dirty = True

    def keep(self, paths: set) -> None:
        """Forget every file but ``paths`` (absolute)."""
        if any(key not in paths for key in self.files):
            self.files = {key: value for key, value in self.files.items() if key in paths}
            self.dirty = True

    def save(self) -> None:
        if not self.dirty:
            return
        from ..io.atomic import open_output

        document = {"format": HASHES_FORMAT, "version": HASHES_VERSION, "files": dict(sorted(self.files.items()))}
        with open_output(self.path, "w") as stream:
            stream.write(json.dumps(document, separators=(",", ":"), allow_nan=False) + "\n")
        self.dirty = False


class Manifest:
    """The entries of one output directory; :meth:`save` writes them (atomically) when changed.

    Parameters
    ----------
    directory : str
        The output directory (``--out-dir``); the manifest is :data:`MANIFEST_NAME` in it.
    entries : dict, optional
        Output path relative to ``directory`` -> entry (see the module).

    Examples
    --------
    >>> from quatanim import batch
    >>> result = batch.run(["samples/walk.bvh"], "resample", {"fps": 30}, out_dir="build/bvh30")
    >>> manifest = Manifest.load("build/bvh30")
    >>> list(manifest.entries), manifest.entries["walk.csv"]["input"]
    (['walk.csv'], 'samples/walk.bvh')
    """

    def __init__(self, directory: str, entries: dict | None = None):
        self.directory = os.fspath(directory)
        self.path = os.path.join(self.directory, MANIFEST_NAME)
        self.entries: dict[str, dict] = entries or {}
        self.dirty = False
        self.hashes = HashCache(os.path.join(self.directory, HASHES_NAME))

    @classmethod
    def load(cls, directory: str) -> "Manifest":
        """Read the manifest of ``directory`` (empty when there is none; a warning when it is unusable)."""
        manifest = cls(directory)
        manifest.hashes = HashCache.load(manifest.hashes.path)
        try:
            with open(manifest.path, "rb") as stream:
                data = stream.read()
        except FileNotFoundError:
            return manifest
        except OSError as error:
            manifest._unusable(f"cannot read it ({(error.strerror or str(error)).lower()})")
            return manifest
        try:
            document = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            manifest._unusable("it is not valid JSON")
            return manifest
        if not isinstance(document, dict) or document.get("format") != MANIFEST_FORMAT:
            manifest._unusable(f"it is not a quatanim manifest (expected \"format\": \"{MANIFEST_FORMAT}\")")
            return manifest
        if document.get("version") != MANIFEST_VERSION or not isinstance(document.get("outputs"), dict):
            manifest._unusable(f"it is version {document.get('version')!r}; expected version {MANIFEST_VERSION}")
            return manifest
        manifest.entries = {key: value for key, value in document["outputs"].items()
                            if isinstance(key, str) and isinstance(value, dict)}
        return manifest

    def _unusable(self, why: str) -> None:
        warnings.warn(f"{self.path}: {why}; rebuilding it, so every output is redone", ManifestWarning, stacklevel=3)
        self.dirty = True

    def key(self, output: str) -> str:
        """The entry key of ``output``: its path relative to the directory, with ``/``."""
        prefix = self.directory.rstrip(os.sep) + os.sep
        relative = output[len(prefix):] if output.startswith(prefix) else ""
        if not relative or any(part in ("", ".", "..") for part in relative.split(os.sep)):
            relative = os.path.relpath(output, self.directory)  # the usual case, planned under it, skips this
        return relative.replace(os.sep, "/")

    def up_to_date(self, output: str, input: str, options: dict, version: str) -> dict | None:
        """The entry of ``output`` when it is up to date for ``input`` with ``options``, else None."""
        entry = self.entries.get(self.key(output))
        if (entry is None or entry.get("options") != options or entry.get("quatanim") != version
                or not isinstance(entry.get("input_sha256"), str) or not isinstance(entry.get("output_sha256"), str)
                or not isinstance(entry.get("record", {}), dict)):
            return None
        digest = self.hashes.digest
        if digest(input) != entry["input_sha256"] or digest(output) != entry["output_sha256"]:
            return None
        resources = entry.get("resources") or {}
        if not isinstance(resources, dict) or any(digest(path) != value for path, value in resources.items()):
            return None
        return entry

    def record(self, output: str, entry: dict, stats: dict | None = None) -> None:
        """Add ``entry``; ``stats`` maps each file hashed for it to its stat then (for :data:`HASHES_NAME`)."""
        self.entries[self.key(output)] = entry
        self.dirty = True
        hashed = {entry.get("input"): entry.get("input_sha256"), output: entry.get("output_sha256"),
                  **(entry.get("resources") or {})}
        for path, stat in (stats or {}).items():
            if path in hashed:
                self.hashes.add(path, hashed[path], stat)

    def forget(self, output: str) -> None:
        """Remove the entry of ``output`` (its file failed: the next run redoes it)."""
        if self.entries.pop(self.key(output), None) is not None:
            self.dirty = True

    def save(self) -> None:
        """Write the manifest (only when changed) through a temporary file and a rename; then the hash cache."""
        if self.dirty:
            from ..io.atomic import open_output

            document = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION,
                        "outputs": dict(sorted(self.entries.items()))}
            with open_output(self.path, "w") as stream:
                stream.write(json.dumps(document, indent=1, sort_keys=False, allow_nan=False) + "\n")
            self.dirty = False
        try:
            if self.hashes.dirty:  # keep only the files the manifest names (removed outputs, old inputs go)
                named = set()
                for key, entry in self.entries.items():
                    named.update((entry.get("input"), os.path.join(self.directory, key), *(entry.get("resources") or ())))
                named.discard(None)
                self.hashes.keep({self.hashes.absolute(path) for path in named if isinstance(path, str)})
            self.hashes.save()
        except (OSError, QuatanimError):
            pass  # only a cache: the next run hashes what it cannot find there
