"""Reader for OpenCRG road files (ASAM OpenCRG 1.x, the four IPLOS data formats).

An OpenCRG file is an ASCII header followed by a data matrix. The header is made of
blocks that start with ``$KEYWORD`` and end at the next line that starts with ``$``;
``*`` in column 1 and ``!`` anywhere start comments; the header ends at a line that
starts with ``$$$$``. The data matrix has one row per lateral cut along the reference
line coordinate ``u`` and one column per ``D:`` channel of the ``$KD_Definition``
block. Channels named ``reference line slope|banking|phi|heading ...`` describe the
reference line; every other channel is a longitudinal section at a lateral position
``v`` (right negative, left positive).

Supported data formats:

``LRFI`` / ``LDFI``
    text, 10 / 20 characters per field, 8 / 4 fields per 80-character record; every
    row starts in a new record and wraps over ``ceil(n_channels / fields_per_record)``
    records; a field whose text starts with ``*`` is NaN.
``KRBI`` / ``KDBI``
    IEEE big-endian 4 / 8 byte floats packed row after row in 80-byte records, the
    last record padded with NaN.

What is *not* interpreted (kept as text in :attr:`CRGData.header`): ``$ROAD_CRG_OPTS``,
``$ROAD_CRG_MODS`` (modifiers such as NaN filling or scaling are not applied) and the
reference-line x/y/geodetic keywords. ``$ROAD_CRG_FILE`` (header parts in another file)
is rejected with :class:`CRGFormatError`.

Units: metres for ``u``, ``v`` and heights, m/m for slope and banking, rad for the
heading angle.
"""

from __future__ import annotations

import logging
import math
import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import overload

import numpy as np
from numpy.typing import NDArray

__all__ = ["CRG_FORMATS", "CRGData", "CRGFormatError", "read_crg"]

logger = logging.getLogger(__name__)

#: Data formats understood by :func:`read_crg`: name -> (kind, bytes or characters per value).
CRG_FORMATS: dict[str, tuple[str, int]] = {
    "LRFI": ("text", 10),
    "LDFI": ("text", 20),
    "KRBI": ("binary", 4),
    "KDBI": ("binary", 8),
}

_RECORD_LENGTH = 80
_HEADER_END = "$$$$"
_BLOCK_NAME = re.compile(r"[A-Z_][A-Z0-9_]*")
_V_IN_CHANNEL = re.compile(r"\bv\s*=\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][-+]?\d+)?)")
_REFERENCE_CHANNEL_KINDS = {
    "slope": "slope",
    "banking": "banking",
    "phi": "heading",
    "heading": "heading",
}


class CRGFormatError(ValueError):
    """An OpenCRG file that cannot be read.

    The message names the file, the block or keyword involved and the reason.
    """

    def __init__(self, source: str | Path, where: str, reason: str) -> None:
        self.source = str(source)
        self.where = where
        self.reason = reason
        super().__init__(f"{self.source}: {where}: {reason}")


@dataclass(frozen=True, eq=False)
class CRGData:
    """Contents of an OpenCRG file.

    Attributes
    ----------
    u : ndarray, shape (n_u,)
        Reference-line coordinate of each data row [m].
    v : ndarray, shape (n_v,)
        Lateral position of each longitudinal section [m], right negative, increasing.
    z : ndarray, shape (n_u, n_v)
        Heights of the long sections [m], relative to the reference line as stored in
        the file; NaN where the file has NaN (binary) or ``*`` fields (text).
    slope : ndarray or None, shape (n_u,)
        Reference-line longitudinal slope channel [m/m] if present. As in OpenCRG,
        entry ``i`` is the slope between rows ``i-1`` and ``i``; entry 0 is unused (NaN).
    banking : ndarray or None, shape (n_u,)
        Reference-line banking (cross slope) channel [m/m] if present; the surface
        rises by ``banking * v`` to the left.
    heading : ndarray or None, shape (n_u,)
        Reference-line heading angle phi [rad] if present (entry 0 unused, NaN).
        It only affects the x/y geometry, not heights.
    header : dict
        Header blocks (upper-case name without ``$``) -> keyword (upper case) -> value
        text with comments removed. ``CT`` holds ``{"text": ...}``; ``KD_DEFINITION``
        holds ``"#"`` (the format), ``"U"`` and ``"D:1"``, ``"D:2"``, ... (channel text).
    format : str
        ``"LRFI"``, ``"LDFI"``, ``"KRBI"`` or ``"KDBI"``.
    source : str
        The file the data came from.
    channels : tuple of str
        Names of the ``D:`` channels in file order.
    """

    u: NDArray[np.float64]
    v: NDArray[np.float64]
    z: NDArray[np.float64]
    slope: NDArray[np.float64] | None
    banking: NDArray[np.float64] | None
    heading: NDArray[np.float64] | None
    header: dict[str, dict[str, str]]
    format: str
    source: str
    channels: tuple[str, ...] = ()

    @property
    def phi(self) -> NDArray[np.float64] | None:
        """Alias of :attr:`heading` (the OpenCRG name of the channel) [rad]."""
        return self.heading

    @property
    def u_increment(self) -> float:
        """Row spacing along the reference line [m]."""
        return float(self.u[1] - self.u[0]) if self.u.size > 1 else math.nan

    @property
    def reference_line_z(self) -> NDArray[np.float64]:
        """Elevation of the reference line at each row [m].

        ``z_ref[0] = REFERENCE_LINE_START_Z`` (0 when absent) and
        ``z_ref[i] = z_ref[i-1] + slope[i] * du``; zero slope without a slope channel.
        """
        start_z = _header_float(self.header, "ROAD_CRG", "REFERENCE_LINE_START_Z", 0.0, self.source)
        if self.slope is None:
            return np.full(self.u.shape, start_z)
        steps = np.nan_to_num(self.slope[1:]) * np.diff(self.u)
        return np.concatenate(([start_z], start_z + np.cumsum(steps)))

    def surface(self, include_reference_line: bool = True) -> NDArray[np.float64]:
        """Height grid of the road surface [m], shape (n_u, n_v).

        Parameters
        ----------
        include_reference_line : bool
            Add the reference-line elevation (integrated slope) and the banking
            ``banking * v`` to the long-section heights, as OpenCRG evaluates a road.
            ``False`` returns :attr:`z` unchanged.
        """
        if not include_reference_line:
            return self.z
        grid = self.z + self.reference_line_z[:, np.newaxis]
        if self.banking is not None:
            grid = grid + np.nan_to_num(self.banking)[:, np.newaxis] * self.v[np.newaxis, :]
        return grid

    def long_section(self, v: float, include_reference_line: bool = False) -> NDArray[np.float64]:
        """Heights along ``u`` at lateral position ``v`` [m].

        Linear interpolation between the two neighbouring long sections; NaN where a
        neighbour that carries weight is NaN.

        Parameters
        ----------
        v : float
            Lateral position [m], right negative; must lie within ``[v[0], v[-1]]``.
        include_reference_line : bool
            Use :meth:`surface` instead of the raw :attr:`z` grid.

        Raises
        ------
        ValueError
            If ``v`` lies outside the long sections.
        """
        grid = self.surface(include_reference_line)
        v_min, v_max = float(self.v[0]), float(self.v[-1])
        tolerance = 1e-9 * max(1.0, abs(v_min), abs(v_max))
        if not (v_min - tolerance <= v <= v_max + tolerance):
            raise ValueError(
                f"v = {v} m must lie within the long sections [{v_min}, {v_max}] m of {self.source}"
            )
        if self.v.size == 1:
            return grid[:, 0].copy()
        right = int(np.clip(np.searchsorted(self.v, v, side="right"), 1, self.v.size - 1))
        left = right - 1
        weight = (v - self.v[left]) / (self.v[right] - self.v[left])
        if weight <= tolerance:
            return grid[:, left].copy()
        if weight >= 1.0 - tolerance:
            return grid[:, right].copy()
        result: NDArray[np.float64] = (1.0 - weight) * grid[:, left] + weight * grid[:, right]
        return result

    def band_average(
        self, v_min: float, v_max: float, include_reference_line: bool = False
    ) -> NDArray[np.float64]:
        """Mean height over the long sections with ``v_min <= v <= v_max`` [m].

        NaN samples are ignored (``nanmean``); a row with no valid sample in the band
        is NaN.

        Parameters
        ----------
        v_min, v_max : float
            Lateral band [m], right negative.
        include_reference_line : bool
            Use :meth:`surface` instead of the raw :attr:`z` grid.

        Raises
        ------
        ValueError
            If ``v_min > v_max`` or no long section lies in the band.
        """
        if not v_min <= v_max:
            raise ValueError(f"band v_min = {v_min} m must be <= v_max = {v_max} m")
        tolerance = 1e-9 * max(1.0, abs(v_min), abs(v_max))
        in_band = (self.v >= v_min - tolerance) & (self.v <= v_max + tolerance)
        if not in_band.any():
            raise ValueError(
                f"no long section of {self.source} lies in the band [{v_min}, {v_max}] m "
                f"(sections span [{self.v[0]}, {self.v[-1]}] m)"
            )
        grid = self.surface(include_reference_line)[:, in_band]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows -> NaN
            result: NDArray[np.float64] = np.nanmean(grid, axis=1)
        return result


def read_crg(path: str | Path) -> CRGData:
    """Read an OpenCRG file.

    Parameters
    ----------
    path : str or Path
        The ``.crg`` file (LRFI, LDFI, KRBI or KDBI data).

    Returns
    -------
    CRGData
        The grid (``u`` [m] x ``v`` [m] -> ``z`` [m]), reference-line channels and header.

    Raises
    ------
    CRGFormatError
        If the header lacks ``REFERENCE_LINE_INCREMENT`` or a format, the format is
        unknown, the channels are inconsistent, or the data are truncated/unparseable.
    OSError
        If the file cannot be read.
    """
    started = time.perf_counter()
    source = Path(path)
    raw = source.read_bytes()
    header_lines, data_bytes = _split_header(raw, source)
    header = _parse_header(header_lines, source)

    if "ROAD_CRG_FILE" in header:
        raise CRGFormatError(
            source, "$ROAD_CRG_FILE", "header parts in other files are not supported"
        )
    if "ROAD_CRG" not in header:
        raise CRGFormatError(source, "$ROAD_CRG", "block missing")
    if "KD_DEFINITION" not in header:
        raise CRGFormatError(source, "$KD_Definition", "block missing")
    definition = header["KD_DEFINITION"]
    data_format = definition.get("#", "").strip().upper()
    if not data_format:
        raise CRGFormatError(source, "$KD_Definition", "no format line '#:LRFI|LDFI|KRBI|KDBI'")
    if data_format not in CRG_FORMATS:
        raise CRGFormatError(
            source,
            "$KD_Definition #:",
            f"unknown format {data_format!r}; supported: {', '.join(CRG_FORMATS)}",
        )
    channels = tuple(definition[key] for key in sorted(_channel_keys(definition), key=_key_index))
    if not channels:
        raise CRGFormatError(source, "$KD_Definition", "no data channels ('D:' lines)")
    channel_names = tuple(channel.split(",")[0].strip() for channel in channels)

    u_increment = _header_float(header, "ROAD_CRG", "REFERENCE_LINE_INCREMENT", None, source)
    if u_increment is None:
        raise CRGFormatError(
            source, "$ROAD_CRG REFERENCE_LINE_INCREMENT", "mandatory keyword missing"
        )
    if not (math.isfinite(u_increment) and u_increment > 0):
        raise CRGFormatError(
            source, "$ROAD_CRG REFERENCE_LINE_INCREMENT", f"= {u_increment} m must be > 0"
        )
    u_start = _header_float(header, "ROAD_CRG", "REFERENCE_LINE_START_U", None, source)
    if u_start is None:
        u_start = _u_start_from_channel(definition.get("U", ""))
    u_end = _header_float(header, "ROAD_CRG", "REFERENCE_LINE_END_U", None, source)
    expected_rows = None if u_end is None else round((u_end - u_start) / u_increment) + 1
    if expected_rows is not None and expected_rows < 1:
        raise CRGFormatError(
            source,
            "$ROAD_CRG REFERENCE_LINE_END_U",
            f"= {u_end} m must be >= REFERENCE_LINE_START_U = {u_start} m",
        )

    kind, width = CRG_FORMATS[data_format]
    if kind == "text":
        matrix = _parse_text_data(data_bytes, len(channels), width, source)
    else:
        matrix = _parse_binary_data(data_bytes, len(channels), width, expected_rows, source)
    if expected_rows is not None and matrix.shape[0] != expected_rows:
        reason = "truncated data" if matrix.shape[0] < expected_rows else "too many data rows"
        raise CRGFormatError(
            source,
            "data",
            f"{reason}: {matrix.shape[0]} rows, but REFERENCE_LINE_START_U/END_U/INCREMENT "
            f"= {u_start}/{u_end}/{u_increment} m give {expected_rows}",
        )
    if matrix.shape[0] < 2:
        raise CRGFormatError(source, "data", f"{matrix.shape[0]} data rows; at least 2 needed")

    reference: dict[str, NDArray[np.float64]] = {}
    section_columns: list[int] = []
    for column, name in enumerate(channel_names):
        kind_of_reference = _reference_channel_kind(name)
        if kind_of_reference is None:
            section_columns.append(column)
        elif kind_of_reference in reference:
            raise CRGFormatError(source, "$KD_Definition", f"channel {name!r} given twice")
        else:
            reference[kind_of_reference] = matrix[:, column].copy()
    if not section_columns:
        raise CRGFormatError(source, "$KD_Definition", "no long-section channels")
    v = _long_section_positions(header, [channels[column] for column in section_columns], source)
    z = np.ascontiguousarray(matrix[:, section_columns])
    u = u_start + u_increment * np.arange(matrix.shape[0], dtype=np.float64)
    data = CRGData(
        u=u,
        v=v,
        z=z,
        slope=reference.get("slope"),
        banking=reference.get("banking"),
        heading=reference.get("heading"),
        header=header,
        format=data_format,
        source=str(source),
        channels=channel_names,
    )
    logger.debug(
        "read %s (%s): %d rows x %d long sections, u %.3f..%.3f m, v %.3f..%.3f m in %.3f s",
        source,
        data_format,
        z.shape[0],
        z.shape[1],
        u[0],
        u[-1],
        v[0],
        v[-1],
        time.perf_counter() - started,
    )
    return data


# --------------------------------------------------------------------------- header


def _split_header(raw: bytes, source: Path) -> tuple[list[str], bytes]:
    """Split the file into header lines and the data bytes after the ``$$$$`` line."""
    position = 0
    lines: list[str] = []
    while position < len(raw):
        newline = raw.find(b"\n", position)
        end = len(raw) if newline < 0 else newline
        line = raw[position:end].decode("latin-1").rstrip("\r")
        position = end + 1
        if line.startswith(_HEADER_END):
            return lines, raw[position:]
        lines.append(line)
    raise CRGFormatError(source, "header", "no '$$$$' line ending the header")


def _strip_comment(line: str) -> str:
    """Remove an inline ``!`` comment and surrounding blanks."""
    return line.split("!", 1)[0].strip()


def _parse_header(lines: list[str], source: Path) -> dict[str, dict[str, str]]:
    """Parse the header blocks into ``{block: {keyword: value text}}``."""
    header: dict[str, dict[str, str]] = {}
    block: str | None = None
    comment_text: list[str] = []
    channel_count = 0
    for line_number, line in enumerate(lines, start=1):
        if line.startswith("$"):
            name = _strip_comment(line[1:]).upper()
            block = name if _BLOCK_NAME.fullmatch(name) else None  # else: end of block
            if block is not None:
                header.setdefault(block, {})
            continue
        if block == "CT":
            comment_text.append(line.rstrip())
            continue
        if line.startswith("*") or block is None:
            continue
        content = _strip_comment(line)
        if not content:
            continue
        if block == "KD_DEFINITION":
            if content.startswith("#:"):
                header[block]["#"] = content[2:].strip()
            elif content[:2].upper() == "D:":
                channel_count += 1
                header[block][f"D:{channel_count}"] = content[2:].strip()
            elif content[:2].upper() == "U:":
                header[block]["U"] = content[2:].strip()
            else:
                logger.debug("%s: line %d in $KD_Definition ignored: %r", source, line_number, line)
            continue
        if "=" not in content and block != "ROAD_CRG":
            logger.debug("%s: line %d in $%s ignored: %r", source, line_number, block, line)
            continue
        if "=" not in content:
            raise CRGFormatError(
                source, f"${block} line {line_number}", f"expected 'KEYWORD = value', got {line!r}"
            )
        keyword, value = content.split("=", 1)
        header[block][keyword.strip().upper()] = value.strip()
    if "CT" in header:
        header["CT"] = {"text": "\n".join(comment_text).strip("\n")}
    return header


@overload
def _header_float(
    header: dict[str, dict[str, str]],
    block: str,
    keyword: str,
    default: float,
    source: str | Path = "",
) -> float: ...


@overload
def _header_float(
    header: dict[str, dict[str, str]],
    block: str,
    keyword: str,
    default: None,
    source: str | Path = "",
) -> float | None: ...


def _header_float(
    header: dict[str, dict[str, str]],
    block: str,
    keyword: str,
    default: float | None,
    source: str | Path = "",
) -> float | None:
    """A numeric header value, ``default`` when absent."""
    text = header.get(block, {}).get(keyword)
    if text is None or text == "":
        return default
    try:
        return float(text.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise CRGFormatError(
            source, f"${block} {keyword}", f"value {text!r} is not a number"
        ) from None


def _channel_keys(definition: dict[str, str]) -> list[str]:
    return [key for key in definition if key.startswith("D:")]


def _key_index(key: str) -> int:
    return int(key[2:])


def _u_start_from_channel(u_channel: str) -> float:
    """Start of u from a ``U:name,unit,start,increment`` line, else 0."""
    parts = [part.strip() for part in u_channel.split(",")]
    if len(parts) >= 3:
        try:
            return float(parts[2])
        except ValueError:
            pass
    return 0.0


def _reference_channel_kind(name: str) -> str | None:
    """``"slope"``, ``"banking"`` or ``"heading"`` for a reference-line channel, else None."""
    words = name.lower().split()
    if len(words) >= 3 and words[0] == "reference" and words[1] == "line":
        return _REFERENCE_CHANNEL_KINDS.get(words[2], f"reference line {words[2]}")
    return None


def _long_section_positions(
    header: dict[str, dict[str, str]], section_channels: list[str], source: Path
) -> NDArray[np.float64]:
    """Lateral positions of the long sections [m] from channel text or header grid."""
    count = len(section_channels)
    explicit = [_V_IN_CHANNEL.search(channel) for channel in section_channels]
    v_right = _header_float(header, "ROAD_CRG", "LONG_SECTION_V_RIGHT", None, source)
    v_left = _header_float(header, "ROAD_CRG", "LONG_SECTION_V_LEFT", None, source)
    v_increment = _header_float(header, "ROAD_CRG", "LONG_SECTION_V_INCREMENT", None, source)
    if all(match is not None for match in explicit):
        v = np.array(
            [
                float(match.group(1).replace("D", "E").replace("d", "e"))
                for match in explicit
                if match
            ],
            dtype=np.float64,
        )
        where = "$KD_Definition long section v"
    elif v_increment is not None:
        if not v_increment > 0:
            raise CRGFormatError(
                source, "$ROAD_CRG LONG_SECTION_V_INCREMENT", f"= {v_increment} m must be > 0"
            )
        if v_right is None and v_left is None:
            v_right = -0.5 * (count - 1) * v_increment  # symmetric road (OpenCRG default)
        elif v_right is None:
            assert v_left is not None
            v_right = v_left - (count - 1) * v_increment
        v = v_right + v_increment * np.arange(count, dtype=np.float64)
        if v_left is not None and abs(v[-1] - v_left) > 1e-6 * max(1.0, abs(v_left)):
            expected = round((v_left - v_right) / v_increment) + 1
            raise CRGFormatError(
                source,
                "$ROAD_CRG LONG_SECTION_V_RIGHT/LEFT/INCREMENT",
                f"= {v_right}/{v_left}/{v_increment} m give {expected} long sections, "
                f"but the data have {count}",
            )
        where = "$ROAD_CRG LONG_SECTION_V_*"
    elif v_right is not None and v_left is not None:
        v = np.linspace(v_right, v_left, count) if count > 1 else np.array([v_right])
        where = "$ROAD_CRG LONG_SECTION_V_RIGHT/LEFT"
    else:
        raise CRGFormatError(
            source,
            "$ROAD_CRG LONG_SECTION_V_*",
            "long-section positions undefined: give 'v = ...' in every long-section channel "
            "or LONG_SECTION_V_INCREMENT (with optional V_RIGHT/V_LEFT)",
        )
    if count > 1 and not np.all(np.diff(v) > 0):
        raise CRGFormatError(source, where, f"long-section positions {v.tolist()} must increase")
    return v


# --------------------------------------------------------------------------- data


def _parse_text_data(
    data_bytes: bytes, channel_count: int, field_width: int, source: Path
) -> NDArray[np.float64]:
    """Parse LRFI/LDFI records into a (rows, channels) matrix."""
    fields_per_record = _RECORD_LENGTH // field_width
    records_per_row = -(-channel_count // fields_per_record)
    text = data_bytes.decode("latin-1")
    lines = text.split("\n")
    if len(lines) == 1 and len(text) > _RECORD_LENGTH:  # fixed-length records, no newlines
        lines = [text[i : i + _RECORD_LENGTH] for i in range(0, len(text), _RECORD_LENGTH)]
    records = [line.rstrip("\r\x1a") for line in lines]
    while records and not records[-1].strip():
        records.pop()
    too_long = [i for i, record in enumerate(records) if len(record.rstrip()) > _RECORD_LENGTH]
    if too_long:
        raise CRGFormatError(
            source, "data", f"record {too_long[0] + 1} is longer than {_RECORD_LENGTH} characters"
        )
    if len(records) % records_per_row:
        raise CRGFormatError(
            source,
            "data",
            f"truncated data: {len(records)} records is not a multiple of the "
            f"{records_per_row} records per row of {channel_count} channels",
        )
    row_count = len(records) // records_per_row
    padded = "".join(record.ljust(_RECORD_LENGTH)[:_RECORD_LENGTH] for record in records)
    fields = np.frombuffer(padded.encode("latin-1"), dtype=f"S{field_width}")
    fields = fields.reshape(row_count, records_per_row * fields_per_record)[:, :channel_count]
    stripped = np.char.strip(fields)
    blank = stripped == b""
    if blank.any():
        row, column = (int(index[0]) for index in np.nonzero(blank))
        raise CRGFormatError(
            source, "data", f"truncated data: row {row + 1} has no value for channel {column + 1}"
        )
    stripped = np.where(np.char.startswith(stripped, b"*"), b"nan", stripped)
    try:
        return stripped.astype(np.float64)
    except ValueError:
        for index, value in np.ndenumerate(stripped):
            try:
                float(value)
            except ValueError:
                raise CRGFormatError(
                    source,
                    "data",
                    f"row {index[0] + 1}, channel {index[1] + 1}: {value.decode('latin-1')!r} "
                    "is not a number",
                ) from None
        raise  # pragma: no cover - astype failed although every field parses


def _parse_binary_data(
    data_bytes: bytes,
    channel_count: int,
    value_size: int,
    expected_rows: int | None,
    source: Path,
) -> NDArray[np.float64]:
    """Parse KRBI/KDBI big-endian records into a (rows, channels) matrix."""
    usable = len(data_bytes) - len(data_bytes) % value_size
    if usable != len(data_bytes):
        logger.warning(
            "%s: %d trailing bytes after the last %d-byte value ignored",
            source,
            len(data_bytes) - usable,
            value_size,
        )
    values = np.frombuffer(data_bytes[:usable], dtype=f">f{value_size}").astype(np.float64)
    if expected_rows is not None:
        needed = expected_rows * channel_count
        if values.size < needed:
            raise CRGFormatError(
                source,
                "data",
                f"truncated data: {values.size} values, but {expected_rows} rows x "
                f"{channel_count} channels need {needed}",
            )
        row_count = expected_rows
    else:
        row_count = values.size // channel_count
        values_per_record = _RECORD_LENGTH // value_size
        # NaN padding of the last record may hold whole rows when rows are short: drop them.
        while row_count > 0:
            row_start = (row_count - 1) * channel_count
            if row_start < values.size - values_per_record or not np.all(
                np.isnan(values[row_start : row_start + channel_count])
            ):
                break
            row_count -= 1
    padding = values[row_count * channel_count :]
    if padding.size and not np.all(np.isnan(padding)):
        logger.warning(
            "%s: %d values after the last data row are not NaN padding", source, padding.size
        )
    return values[: row_count * channel_count].reshape(row_count, channel_count)
