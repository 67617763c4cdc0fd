"""Where the package's shipped data lives (``config/default.yaml``, ``config/wells/*.csv``), in every install.

The data is installed by ``setup.py``'s ``data_files`` under ``<prefix>/share/drill_twin/``, the place ROS tools
expect it (``ros2 run ... --params-file <prefix>/share/drill_twin/config/default.yaml``). What ``<prefix>`` is
depends on the install, so :func:`share_dirs` searches, in this order:

1. the source tree (a checkout, ``pip install -e .``, ``colcon build --symlink-install``): the repository root;
2. the install prefix of the imported package: the nearest ancestor ``P`` of the package directory with a
   ``P/share/drill_twin`` (``colcon build``: ``install/drill_twin``; ``/opt/ros/jazzy``; ``pip install --prefix``,
   ``--user`` or into a venv), so the data always matches the code that runs, sourced or not;
3. the ament index (``ament_index_python.get_package_share_directory``, from ``AMENT_PREFIX_PATH``: a sourced ROS or
   colcon workspace), when ``ament_index_python`` is importable;
4. the data directories of Python's install schemes (where pip writes ``data_files``: ``sys.prefix``, the user base).

No ROS import is needed (``ament_index_python`` is optional and pure Python).
"""
from __future__ import annotations

import sysconfig
from pathlib import Path

PACKAGE = "drill_twin"


def _package_dir() -> Path:
    return Path(__file__).resolve().parent.parent  # drill_twin/


def _ament_share() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except Exception:  # noqa: BLE001 - not importable, AMENT_PREFIX_PATH unset, or the package is not indexed
        return None


def _scheme_data_dirs() -> list[Path]:
    dirs = []
    for scheme in (sysconfig.get_default_scheme(), sysconfig.get_preferred_scheme("user")):
        try:
            dirs.append(Path(sysconfig.get_path("data", scheme)) / "share" / PACKAGE)
        except (KeyError, ValueError):  # a scheme this platform does not define
            continue
    return dirs


def share_dirs() -> list[Path]:
    """Candidate data roots (each holding ``config/``), in search order, without duplicates; not all exist."""
    pkg = _package_dir()
    found = [pkg.parent]
    found += [p / "share" / PACKAGE for p in pkg.parents if (p / "share" / PACKAGE).is_dir()][:1]
    ament = _ament_share()
    if ament is not None:
        found.append(ament)
    found += _scheme_data_dirs()
    out: list[Path] = []
    for d in found:
        if d not in out:
            out.append(d)
    return out


def share_dir() -> Path:
    """The first data root that holds ``config/default.yaml`` (the source tree's root if none does)."""
    for d in share_dirs():
        if (d / "config" / "default.yaml").is_file():
            return d
    return _package_dir().parent


def wells_dirs() -> list[Path]:
    """Candidate folders of the shipped wells (``config/wells``), in search order; not all exist."""
    return [d / "config" / "wells" for d in share_dirs()]


__all__ = ["PACKAGE", "share_dir", "share_dirs", "wells_dirs"]
