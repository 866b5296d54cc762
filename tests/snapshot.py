"""What a test's own folder holds, to show that nothing was written where it should not be."""

from pathlib import Path


def tree(root) -> dict:
    """Every file and folder under ``root`` (relative path -> size, None for a folder)."""
    root = Path(root)
    return {p.relative_to(root).as_posix(): (None if p.is_dir() else p.stat().st_size)
            for p in sorted(root.rglob("*"))}
