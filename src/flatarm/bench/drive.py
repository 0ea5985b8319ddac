"""Moved to :mod:`flatarm.files.drive_profile` (a drive profile is a file format); the names are served from there
with a DeprecationWarning for one release.  :func:`flatarm.bench.drive_profile` stays, without one."""

from ..base.deprecation import moved_names

__getattr__ = moved_names("flatarm.bench.drive", "flatarm.files.drive_profile")
