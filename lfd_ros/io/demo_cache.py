"""A cache of the features read from demonstration bags (``load_demonstration``'s slow part).

Reading a bag decodes every message (about 50 000 for a 14 s demonstration at the 500 Hz state
rate: 2-4 s), and one demonstration is read by several processes in turn: the recorder's
perception after the stop, the feature scorer, the segmenter (SegmentBag), the skill server
(LearnTask) and the main job. The features on their time base (``t``, the feature matrix, the
names and the phases) are kept in ``$LFD_DEMO_CACHE`` (default
``$XDG_CACHE_HOME/lfd_ros/demos``, else ``~/.cache/lfd_ros/demos``; ``0`` or ``off``: no cache),
one ``.npz`` per key. The key hashes the bag's absolute path, the name, size and modification
time of each of its data files (everything but ``metadata.yaml``, which the recorder rewrites
after the stop and which is read fresh every time), the reading's options and
:data:`CACHE_VERSION`: a bag that changes, or a different rate, is read again. A cache that
cannot be read or written is skipped (logged), never an error.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

#: bump when what is cached, or how it is computed, changes
CACHE_VERSION = 1
#: files kept: beyond, the least recently written are removed down to :data:`KEEP`
MAX_FILES, KEEP = 400, 300
Cached = tuple[NDArray[np.float64], NDArray[np.float64], tuple[str, ...],
               NDArray[np.int_] | None, tuple[str, ...]]


def cache_dir() -> Path | None:
    """The cache folder (module docstring), or None when the cache is off."""
    env = os.environ.get('LFD_DEMO_CACHE', '')
    if env.lower() in ('0', 'off', 'false', 'no'):
        return None
    if env:
        return Path(env)
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'lfd_ros' / 'demos'


def cache_key(bag: Path, options: Sequence[str]) -> str | None:
    """The key of ``bag`` read with ``options`` (None when its files cannot be listed)."""
    h = hashlib.sha256(f'v{CACHE_VERSION}|{bag.resolve()}'.encode())
    try:
        files = sorted(p for p in bag.iterdir() if p.is_file() and p.name != 'metadata.yaml')
        for p in files:
            st = p.stat()
            h.update(f'|{p.name}:{st.st_size}:{st.st_mtime_ns}'.encode())
    except OSError:
        return None
    if not files:
        return None
    for opt in options:
        h.update(f'|{opt}'.encode())
    return h.hexdigest()[:32]


def load(key: str | None) -> Cached | None:
    """The cached features of ``key``, or None."""
    folder = cache_dir()
    if key is None or folder is None:
        return None
    path = folder / f'{key}.npz'
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            phases = z['phases'] if z['has_phases'] else None
            return (z['t'], z['features'], tuple(str(n) for n in z['names']),
                    phases, tuple(str(n) for n in z['phase_names']))
    except (OSError, ValueError, KeyError) as err:
        log.warning('demonstration cache %s unreadable (%s): reading the bag', path, err)
        return None


def store(key: str | None, data: Cached) -> None:
    """Keep ``data`` under ``key`` (atomically: a temporary file renamed into place)."""
    folder = cache_dir()
    if key is None or folder is None:
        return
    t, x, names, phases, phase_names = data
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix='.npz.tmp')
        with os.fdopen(fd, 'wb') as f:
            np.savez(f, t=t, features=x, names=np.array(names, dtype=str),
                     has_phases=np.array(phases is not None),
                     phases=phases if phases is not None else np.zeros(0, dtype=int),
                     phase_names=np.array(phase_names, dtype=str))
        os.replace(tmp, folder / f'{key}.npz')
    except OSError as err:
        log.warning('demonstration cache %s not written: %s', folder, err)
        return
    prune(folder)


def prune(folder: Path) -> None:
    """Remove the oldest cache files beyond :data:`MAX_FILES` (down to :data:`KEEP`)."""
    try:
        files = list(folder.glob('*.npz'))
        if len(files) <= MAX_FILES:
            return
        files.sort(key=lambda p: p.stat().st_mtime_ns)
        for p in files[:len(files) - KEEP]:
            p.unlink(missing_ok=True)
    except OSError as err:      # another process pruning at the same time
        log.debug('demonstration cache %s: pruning stopped: %s', folder, err)
