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

The file is replaced atomically each time it is saved, and an entry is added
only after its output was renamed into place, so an interrupted run leaves a
manifest that is right about every output it names. A manifest that cannot be
read, or is not quatanim's, gives a warning and is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings

from ..errors import QuatanimWarning

MANIFEST_NAME = ".quatanim-manifest.json"
MANIFEST_FORMAT = "quatanim-manifest"
MANIFEST_VERSION = 1
#: bytes read at a time when hashing
HASH_BLOCK = 1 << 20


class ManifestWarning(QuatanimWarning):
    """The manifest of an output directory was unreadable or foreign and is being rebuilt."""


def file_hash(path: str) -> str | None:
    """SHA-256 (hex) of the bytes of ``path``; None when it cannot be read."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as stream:
            while True:
                block = stream.read(HASH_BLOCK)
                if not block:
                    break
                digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()


class Manifest:
    """The entries of one output directory; :meth:`save` writes them (atomically) when changed."""

    def __init__(self, directory: str, entries: dict | None = None):
        self.directory = directory
        self.path = os.path.join(directory, MANIFEST_NAME)
        self.entries: dict[str, dict] = entries or {}
        self.dirty = False

    @classmethod
    def load(cls, directory: str) -> "Manifest":
        """Read the manifest of ``directory`` (empty when there is none; a warning when it is unusable)."""
        manifest = cls(directory)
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
        return os.path.relpath(output, self.directory).replace(os.sep, "/")

    def up_to_date(self, output: str, input: str, options: dict, version: str) -> dict | None:
        """The entry of ``output`` when it is up to date for ``input`` with ``options``, else None."""
        entry = self.entries.get(self.key(output))
        if (entry is None or entry.get("options") != options or entry.get("quatanim") != version
                or not isinstance(entry.get("input_sha256"), str) or not isinstance(entry.get("output_sha256"), str)
                or not isinstance(entry.get("record", {}), dict)):
            return None
        if file_hash(input) != entry["input_sha256"] or file_hash(output) != entry["output_sha256"]:
            return None
        resources = entry.get("resources") or {}
        if not isinstance(resources, dict) or any(file_hash(path) != digest for path, digest in resources.items()):
            return None
        return entry

    def record(self, output: str, entry: dict) -> None:
        self.entries[self.key(output)] = entry
        self.dirty = True

    def forget(self, output: str) -> None:
        if self.entries.pop(self.key(output), None) is not None:
            self.dirty = True

    def save(self) -> None:
        """Write the manifest (only when changed) through a temporary file and a rename."""
        if not self.dirty:
            return
        from ..io.atomic import open_output

        document = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION,
                    "outputs": dict(sorted(self.entries.items()))}
        with open_output(self.path, "w") as stream:
            stream.write(json.dumps(document, indent=1, sort_keys=False, allow_nan=False) + "\n")
        self.dirty = False
