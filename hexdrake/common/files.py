"""Files hexdrake writes and reads: atomic writes, and the policies' parameter files.

Every file is written to a hidden temporary beside its destination, flushed
and fsynced, then renamed over it: a reader (or a run killed mid-write) sees
the old file or the new one, never half of one. The temporary is removed if
writing fails.

Parameter files are `.npz` without pickle: `theta` (float64), `policy` (str),
`config` (the resolved training config as YAML text), `reward` (float). Every
.npz read goes through `read_npz`, which checks each array's header (dtype,
dimensions, element count) before loading it. Output paths are checked
before the work that produces them (`check_output_file`, `check_output_dir`).
The finished pieces of resumable work (an evaluation's cells, a course run's
walks) are JSON files (`atomic_write_json`, `read_json`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import secrets
import stat
import tempfile
import tokenize
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from hexdrake.common.limits import MAX_FILE_ARRAY_BYTES, MAX_FILE_ELEMENTS, MAX_PARAMETER_MAGNITUDE, MAX_YAML_BYTES


class FileWriteError(ValueError):
    """A file could not be written (disk full, permissions, a directory in the way); the message names it."""


def _temporary_name(name: str) -> str:
    return f".{name}.{os.getpid()}.{secrets.token_hex(4)}.part"


def _sweep_stale_temporaries(path: Path) -> None:
    """Removes the temporaries of `path` that a killed writer left (its process gone): a SIGKILL mid-write leaves
    the old file intact, and the next write of that file takes the orphan away."""
    prefix = f".{path.name}."
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    for entry in entries:
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(".part")):
            continue
        pid_text = name[len(prefix) : -len(".part")].split(".")[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:
            with contextlib.suppress(OSError):
                entry.unlink()
        except (PermissionError, OverflowError, OSError):
            continue  # alive under another user, or no such pid value: not ours to remove


#: The longest file name most file systems take (bytes).
NAME_MAX = 255


def check_temporary_name(path: str | Path, what: str) -> None:
    """Refuses, before any work, an output whose atomic-write temporary name would be too long for the file
    system (the temporary adds about 25 characters to the name)."""
    name = Path(path).name
    longest = len(_temporary_name(name).encode()) + 2  # the pid may grow by a digit or two
    if longest > NAME_MAX:
        raise ValueError(
            f"{what}: the file name {name[:40]}... is {len(name.encode())} bytes; at most "
            f"{len(name.encode()) - (longest - NAME_MAX)} fit (files are written through a temporary "
            "name beside them)"
        )


@contextlib.contextmanager
def atomic_writer(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Opens a temporary beside `path` for writing ("w" text, "wb" bytes); renames it over `path` on success."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_writer: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    _sweep_stale_temporaries(path)
    # Unique per writer: two processes (or threads) writing one file never share a temporary.
    tmp = path.with_name(_temporary_name(path.name))
    try:
        with open(tmp, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError):
            raise FileWriteError(f"cannot write {path}: {exc.strerror or exc}") from exc
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    with atomic_writer(path, "w") as f:
        f.write(text)
    return Path(path)


def atomic_write_csv(path: str | Path, columns: Sequence[str], rows: Iterable[dict]) -> Path:
    """A CSV of `rows` under the header `columns`, floats to 9 significant digits, written atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in row.items()})
    return atomic_write_text(path, buffer.getvalue())


def atomic_write_json(path: str | Path, value: Any) -> Path:
    """`value` as JSON, written atomically; floats keep every bit (NaN and infinity as JavaScript's literals)."""
    return atomic_write_text(path, json.dumps(value))


def read_json(path: str | Path, what: str, limit: int) -> Any:
    """The value a file of `atomic_write_json` holds, of at most `limit` bytes (ValueError naming the file and
    what to do otherwise): the finished pieces of resumable work, which a rerun of the same command redoes once
    removed."""
    data = read_bounded(path, what, limit)
    try:
        return json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{what} {path}: not JSON ({exc}); remove it, and the same command redoes it") from exc


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_writer(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_savez(path: str | Path, **arrays: Any) -> Path:
    """`np.savez` into `path` atomically (no pickled objects: every value must be a plain array)."""
    with atomic_writer(path, "wb") as f:
        np.savez(f, **arrays)
    return Path(path)


def save_parameters(
    path: str | Path, theta: np.ndarray, policy: str, config_yaml: str = "", reward: float = float("nan")
) -> Path:
    """Writes a parameter file atomically (a killed write leaves the old file intact)."""
    return atomic_savez(
        path,
        theta=np.asarray(theta, dtype=np.float64),
        policy=np.array(policy),
        config=np.array(config_yaml),
        reward=np.array(reward),
    )


@dataclass(frozen=True)
class ArraySpec:
    """What one member of an .npz file must be: dtype kinds ("f" float, "U" text, ...) and dimensions."""

    kinds: str
    ndim: int | None = None
    required: bool = True


def _file_kind(path: Path) -> str:
    """ "missing", "directory", "special" (a device such as /dev/zero, a FIFO, a socket: reading those could block
    or never end) or "regular"; OSError for a path that cannot be looked at."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "missing"
    if stat.S_ISDIR(mode):
        return "directory"
    return "regular" if stat.S_ISREG(mode) else "special"


def check_regular_file(path: str | Path, what: str) -> None:
    """Refuses, before anything is opened for reading, a path that is missing, a directory, or not a regular
    file."""
    path = Path(path)
    try:
        kind = _file_kind(path)
    except OSError as exc:
        raise ValueError(f"{what} {path}: cannot be read ({exc.strerror or exc})") from exc
    if kind == "missing":
        raise ValueError(f"{what} {path}: no such file")
    if kind == "directory":
        raise ValueError(f"{what} {path}: is a directory; give a file")
    if kind == "special":
        raise ValueError(f"{what} {path}: not a regular file (a device, FIFO or socket); give a file")


def read_bounded(path: str | Path, what: str, limit: int) -> bytes:
    """The bytes of a regular file of at most `limit` bytes (ValueError naming the file otherwise); reads at most
    limit + 1 bytes whatever the file claims its size is."""
    check_regular_file(path, what)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise ValueError(f"{what} {path}: cannot be read ({exc.strerror or exc})") from exc
    if len(data) > limit:
        raise ValueError(f"{what} {path}: more than {limit} bytes; at most {limit} are read")
    return data


def read_number_csv(
    path: str | Path,
    label: str,
    kind: str,
    columns: Sequence[str],
    floats: Iterable[str],
    integers: Iterable[str] = (),
    limit: int = MAX_YAML_BYTES * 50,
    empty: str | None = None,
) -> list[dict]:
    """The rows of a CSV file of at most `limit` bytes (`label` names it in read errors), the `floats` and `integers`
    columns converted; ValueError naming the file and, as the case may be, the missing columns (the file is then not
    `kind`, e.g. "an attribution.csv"), a file with no rows (`empty` given: what to do about it), or the line and
    column of a value that is not a number."""
    text = read_bounded(path, label, limit).decode("utf-8", errors="replace")
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in columns if c not in (reader.fieldnames or [])]
    if missing:
        raise ValueError(f"{path}: not {kind} (missing column(s) {missing})")
    rows = list(reader)
    if not rows and empty is not None:
        raise ValueError(f"{path}: {empty}")
    integers = set(integers)
    names = [*floats, *integers]
    for line, row in enumerate(rows, 2):
        for k in names:
            try:
                row[k] = int(row[k]) if k in integers else float(row[k])
            except (TypeError, ValueError):
                raise ValueError(f"{path}, line {line}: column {k!r} holds {row[k]!r}, not a number") from None
    return rows


def read_npz(path: str | Path, spec: dict[str, ArraySpec], what: str) -> dict[str, np.ndarray]:
    """Reads the members `spec` names from an .npz file, checking each header before loading any data.

    Refuses, with a ValueError naming the file and the problem: a file that is
    not a zip archive, a member holding Python objects (pickle), an unexpected
    dtype or dimension, more than MAX_FILE_ELEMENTS elements or MAX_FILE_ARRAY_BYTES bytes, or text of more
    than MAX_YAML_BYTES characters.
    """
    path = Path(path)
    try:
        kind = _file_kind(path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from exc
    if kind == "missing":
        raise ValueError(f"{path}: no such {what}")
    if kind == "directory":
        raise ValueError(f"{path}: is a directory, not a {what}")
    if kind == "special":
        raise ValueError(f"{path}: not a regular file (a device, FIFO or socket), not a {what}")
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"{path}: not a {what} (not an .npz archive, or truncated)") from exc
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from exc
    out: dict[str, np.ndarray] = {}
    with archive:
        members = {name[:-4]: name for name in archive.namelist() if name.endswith(".npy")}
        for key, member_spec in spec.items():
            if key not in members:
                if member_spec.required:
                    raise ValueError(f"{path}: not a hexdrake {what} (no '{key}' array; it has {sorted(members)})")
                continue
            try:
                with archive.open(members[key]) as f:
                    version = np.lib.format.read_magic(f)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                    elif version == (2, 0):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                    else:
                        raise ValueError(f"{path}: '{key}' uses .npy format {version}; 1.0 and 2.0 are read")
                    if dtype.hasobject:
                        raise ValueError(f"{path}: '{key}' holds Python objects (pickle), which are refused")
                    count = math.prod(shape)
                    if count > MAX_FILE_ELEMENTS:
                        raise ValueError(
                            f"{path}: '{key}' declares {count:.3g} elements; at most {MAX_FILE_ELEMENTS:g} are read"
                        )
                    if count * dtype.itemsize > MAX_FILE_ARRAY_BYTES:
                        raise ValueError(
                            f"{path}: '{key}' declares {count * dtype.itemsize:.3g} bytes; at most "
                            f"{MAX_FILE_ARRAY_BYTES:.3g} are read"
                        )
                    if dtype.kind == "U" and count * (dtype.itemsize // 4) > MAX_YAML_BYTES:
                        raise ValueError(
                            f"{path}: '{key}' declares {count * (dtype.itemsize // 4):.3g} characters "
                            f"of text; at most {MAX_YAML_BYTES:g} are read"
                        )
                    if dtype.kind not in member_spec.kinds:
                        raise ValueError(
                            f"{path}: '{key}' has dtype {dtype}; expected "
                            f"{' or '.join(_KIND_NAMES[k] for k in member_spec.kinds)}"
                        )
                    if member_spec.ndim is not None and len(shape) != member_spec.ndim:
                        raise ValueError(f"{path}: '{key}' has shape {shape}; expected {member_spec.ndim} dimension(s)")
                with archive.open(members[key]) as f:
                    out[key] = np.lib.format.read_array(f, allow_pickle=False)
            except (zipfile.BadZipFile, EOFError, OSError) as exc:
                raise ValueError(f"{path}: '{key}' is truncated or corrupt ({exc})") from exc
            except (RuntimeError, NotImplementedError) as exc:  # zipfile: an encrypted or unknown-compression member
                raise ValueError(
                    f"{path}: '{key}' cannot be read ({exc}); .npz members are stored or deflated, unencrypted"
                ) from exc
            except (tokenize.TokenError, SyntaxError) as exc:  # numpy parses the .npy header as a Python literal
                raise ValueError(f"{path}: '{key}' has a corrupt .npy header") from exc
            except ValueError as exc:
                if str(exc).startswith(str(path)):
                    raise
                raise ValueError(f"{path}: '{key}' is not a valid array ({exc})") from exc
    return out


_KIND_NAMES = {
    "f": "floating point",
    "i": "integer",
    "u": "unsigned integer",
    "U": "text",
    "b": "boolean",
    "c": "complex",
}

_PARAMETER_FILE = {
    "theta": ArraySpec("f", 1),
    "policy": ArraySpec("U", 0),
    "config": ArraySpec("U", 0, False),
    "reward": ArraySpec("fi", 0, False),
    # A PPO export's trainer and that trainer's whole configuration (hexdrake.rl.ppo.export_policy).
    "trainer": ArraySpec("U", 0, False),
    "trainer_config": ArraySpec("U", 0, False),
}


def load_parameters(path: str | Path, policy: str | None = None, expected_size: int | None = None) -> dict:
    """Reads and checks a parameter file: no pickle, float theta, finite values, the right policy and length.

    The one reader of parameter files: returns theta, policy, config (the training's YAML), reward (NaN where not
    recorded), and trainer and trainer_config ("" for CMA-ES's files, which record neither)."""
    path = Path(path)
    data = read_npz(path, _PARAMETER_FILE, "parameter file")
    theta = data["theta"].astype(np.float64, copy=False)
    stored_policy = str(data["policy"])
    config = str(data["config"]) if "config" in data else ""
    reward = float(data["reward"]) if "reward" in data else float("nan")
    if not np.all(np.isfinite(theta)):
        raise ValueError(f"{path}: theta contains NaN or inf")
    if theta.size and np.max(np.abs(theta)) > MAX_PARAMETER_MAGNITUDE:
        raise ValueError(
            f"{path}: theta holds {np.max(np.abs(theta)):.3g}; network weights of a trained policy stay "
            f"within +-{MAX_PARAMETER_MAGNITUDE:g} (their products would overflow)"
        )
    if policy is not None and stored_policy != policy:
        raise ValueError(f"{path}: parameters are for policy {stored_policy!r}, not {policy!r}")
    if expected_size is not None and theta.size != expected_size:
        raise ValueError(
            f"{path}: policy {stored_policy!r} needs {expected_size} parameters, the file has {theta.size}"
        )
    return {
        "theta": theta,
        "policy": stored_policy,
        "config": config,
        "reward": reward,
        "trainer": str(data["trainer"]) if "trainer" in data else "",
        "trainer_config": str(data["trainer_config"]) if "trainer_config" in data else "",
    }


# ------------------------------------------------------------ output paths
def check_output_file(path: str | Path, what: str, suffix: str | None = None) -> Path:
    """Refuses, before any work, an output file that cannot be written: a directory, a missing or
    unwritable parent directory, the wrong suffix, or a name too long for its atomic-write temporary."""
    path = Path(path)
    check_path_length(path, what)
    check_temporary_name(path, what)
    if suffix is not None and path.suffix.lower() != suffix:
        raise ValueError(f"{what}: expected a {suffix} path, got {path}")
    if path.is_dir():
        raise ValueError(f"{what}: {path} is a directory; give a file path")
    parent = path.parent
    if not parent.is_dir():
        raise ValueError(f"{what}: the directory {parent} does not exist")
    _probe_writable(parent, what)
    return path


def check_output_dir(path: str | Path, what: str) -> Path:
    """Refuses a run directory that is a file, or whose nearest existing ancestor is not a writable directory."""
    path = Path(path)
    check_path_length(path, what)
    _refuse_broken_link(path, what)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{what}: {path} exists and is not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"{what}: {existing} is not a directory")
    _probe_writable(existing, what)
    return path


def _refuse_broken_link(path: Path, what: str) -> None:
    """A symbolic link that leads nowhere (dangling, or a loop) is named as such, not met later as 'File exists'."""
    for candidate in (path, *path.parents):
        if not candidate.is_symlink():
            continue
        try:
            candidate.stat()
        except FileNotFoundError:
            raise ValueError(
                f"{what}: {candidate} is a symbolic link to {os.readlink(candidate)}, which does not exist"
            ) from None
        except OSError as exc:  # ELOOP
            raise ValueError(f"{what}: {candidate} is a symbolic link that leads nowhere ({exc.strerror})") from None


def check_path_length(path: Path, what: str) -> None:
    """Refuses a path with a component longer than the file system takes (NAME_MAX bytes, less what the
    atomic-write temporaries add to the files written inside it)."""
    for part in path.parts:
        if len(part.encode()) > NAME_MAX:
            raise ValueError(
                f"{what}: the name {part[:40]}... is {len(part.encode())} bytes; a file or directory "
                f"name takes at most {NAME_MAX}"
            )


def _probe_writable(directory: Path, what: str) -> None:
    try:
        fd, probe = tempfile.mkstemp(prefix=".hexdrake-write-test-", dir=directory)
    except OSError as exc:
        raise ValueError(f"{what}: cannot write in {directory} ({exc.strerror or exc})") from exc
    os.close(fd)
    os.unlink(probe)


def make_dirs_undoably(path: Path) -> list[Path]:
    """Creates `path` and its missing parents; returns those it created (deepest last) for `remove_created`."""
    created: list[Path] = []
    missing = []
    p = path
    while not p.exists():
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        d.mkdir()
        created.append(d)
    return created


def remove_created(created: list[Path]) -> None:
    """Removes directories `make_dirs_undoably` created, if they are still empty."""
    for d in reversed(created):
        with contextlib.suppress(OSError):
            d.rmdir()
