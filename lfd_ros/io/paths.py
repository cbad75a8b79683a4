"""Paths in requests, confined to configured roots (the nodes' ``bag_roots``)."""

from __future__ import annotations

from pathlib import Path

from lfd_ros.io.errors import PathError


def resolve_in_roots(path: str, roots: list[Path]) -> Path:
    """``path`` (relative to a root, or absolute below it) resolved inside one of ``roots``.

    Raises :class:`PathError` for an empty path, a ``..`` component, a path that resolves
    (symlinks included) outside every root, or one that does not exist.
    """
    if not path:
        raise PathError('empty path')
    if '..' in Path(path).parts:
        raise PathError(f'path {path!r} contains ".." (paths must stay inside the bag roots)')
    cand = Path(path)
    for root in roots:
        full = (cand if cand.is_absolute() else root / cand).resolve()
        if full.is_relative_to(root) and full.exists():
            return full
    for root in roots:
        full = (cand if cand.is_absolute() else root / cand).resolve()
        if full.is_relative_to(root):
            raise PathError(f'{path!r} does not exist in bag root {str(root)!r}')
    raise PathError(f'{path!r} is outside the bag roots {[str(r) for r in roots]}')
