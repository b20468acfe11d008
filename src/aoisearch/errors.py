"""The error hierarchy of aoisearch.

Every error the package raises on bad input derives from :class:`AoiSearchError`, so a caller can
catch them all at once; each message names the parameter, the value received, what was expected and
how to fix it.
"""

from __future__ import annotations


class AoiSearchError(Exception):
    """Base class of every error aoisearch raises on purpose."""


class ConfigError(AoiSearchError, ValueError):
    """A configuration value (or an unknown configuration name) is not allowed."""


class MapFormatError(AoiSearchError, ValueError):
    """A map file or array is missing, corrupt, of the wrong shape, or holds values out of range."""


class ImportFailedError(AoiSearchError, ValueError):
    """An image, raster or vector file cannot be turned into a map."""


class CheckpointError(AoiSearchError, ValueError):
    """A checkpoint is missing, corrupt or does not match the network it is loaded into."""


class FieldError(AoiSearchError, RuntimeError):
    """A field operation (vehicle link, geo-referencing, flight plan) cannot proceed safely."""
