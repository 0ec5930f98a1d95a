"""Property-based tests of the ``.tir`` parser and writer (hypothesis).

1. Mutations of valid file texts: `parse_tir` either succeeds or raises `TirFormatError`, never any
   other exception; and whatever it accepts, `format_tir` writes back faithfully (or refuses with a
   `TirFormatError`).
2. Random sections, keys, values, comments and shape tables survive `format_tir` -> `parse_tir`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tiremodels.io.tir import (
    TirFile,
    TirFormatError,
    TirShape,
    TirValue,
    format_tir,
    parse_tir,
    read_tir,
)

FIXTURES = Path(__file__).resolve().parent / "fixtures"

SMALL_VALID_TEXT = """[MDI_HEADER]
FILE_TYPE = 'tir'
! a comment line
[UNITS]
LENGTH = 'mm'
FORCE = 'kN'
ANGLE = 'degree'
[MODEL]
FITTYP = 62                 $ MF 6.2
TYRESIDE = Left
NAME = "quoted $ string"
[DIMENSION]
UNLOADED_RADIUS = 313.5     $ mm
WIDTH = 2.05E2
RIM_RADIUS = 1.905D2
[SHAPE]
{radial width}
 1.0  0.0
 0.9  1.0
[VERTICAL]
FNOMIN = 4
VERTICAL_STIFFNESS = .2
"""

BASE_TEXTS = [SMALL_VALID_TEXT] + [
    path.read_bytes().decode("utf-8") for path in sorted(FIXTURES.glob("*.tir"))
]

FUZZ_SETTINGS = settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)

SPECIAL_CHARACTERS = list("=[]$!'\"{} \t\r\n.+-eEdD019_aZ")
garbage = st.text(
    alphabet=st.one_of(st.sampled_from(SPECIAL_CHARACTERS), st.characters()), max_size=20
)


@st.composite
def mutated_texts(draw: st.DrawFn) -> str:
    """A valid file text with one to five random edits."""
    lines = draw(st.sampled_from(BASE_TEXTS)).replace("\r\n", "\n").split("\n")
    for _ in range(draw(st.integers(min_value=1, max_value=5))):
        if not lines:
            lines = [""]
        operation = draw(
            st.sampled_from(
                ["delete", "duplicate", "swap", "insert_chars", "insert_line", "replace_value"]
            )
        )
        at = draw(st.integers(min_value=0, max_value=len(lines) - 1))
        if operation == "delete":
            del lines[at]
        elif operation == "duplicate":
            lines.insert(at, lines[at])
        elif operation == "swap":
            other = draw(st.integers(min_value=0, max_value=len(lines) - 1))
            lines[at], lines[other] = lines[other], lines[at]
        elif operation == "insert_chars":
            line = lines[at]
            cut = draw(st.integers(min_value=0, max_value=len(line)))
            lines[at] = line[:cut] + draw(garbage) + line[cut:]
        elif operation == "insert_line":
            lines.insert(at, draw(garbage))
        else:
            key, equals, _ = lines[at].partition("=")
            lines[at] = key + (equals or "=") + draw(garbage)
    text = draw(st.sampled_from(["\n", "\r\n", "\r"])).join(lines)
    if draw(st.booleans()):
        text = text[: draw(st.integers(min_value=0, max_value=len(text)))]
    return text


def assert_same_content_except_units(first: TirFile, second: TirFile) -> None:
    """Same sections (other than [UNITS], which the writer puts in SI), values, comments, shape."""

    def without_units(tir: TirFile) -> dict[str, dict[str, TirValue]]:
        return {name: entries for name, entries in tir.sections.items() if name != "UNITS"}

    first_sections, second_sections = without_units(first), without_units(second)
    assert list(first_sections) == list(second_sections)
    for name, entries in first_sections.items():
        assert list(entries.items()) == list(second_sections[name].items()), name
        for key, value in entries.items():
            assert type(second_sections[name][key]) is type(value), (name, key)
    assert first.shape == second.shape
    assert {k: v for k, v in first.comments.items() if k[0] != "UNITS"} == {
        k: v for k, v in second.comments.items() if k[0] != "UNITS"
    }


@FUZZ_SETTINGS
@given(mutated_texts())
def test_mutated_text_either_parses_or_raises_tir_format_error(text: str) -> None:
    try:
        tir = parse_tir(text, source="fuzz.tir")
    except TirFormatError as error:
        assert error.path == "fuzz.tir"
        assert error.line is None or error.line >= 1
        assert str(error).startswith("fuzz.tir")
        return
    try:
        written = format_tir(tir)
    except TirFormatError:
        return
    assert_same_content_except_units(tir, parse_tir(written))


@FUZZ_SETTINGS
@given(garbage)
def test_random_text_either_parses_or_raises_tir_format_error(text: str) -> None:
    with contextlib.suppress(TirFormatError):
        parse_tir(text)


@settings(max_examples=50, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_in_a_file_either_read_or_raise_tir_format_error(data: bytes) -> None:
    descriptor, name = tempfile.mkstemp(suffix=".tir")
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(data)
        with contextlib.suppress(TirFormatError):
            read_tir(name)
    finally:
        os.unlink(name)


# ---------------------------------------------------------------------------------------------
# random content round trip

names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,20}", fullmatch=True).map(str.upper)
section_names = names.filter(lambda name: name not in {"UNITS", "SHAPE"})
single_line_text = st.text(
    alphabet=st.characters(exclude_categories=["Cs"], exclude_characters="\r\n"),
    max_size=30,
)
values: st.SearchStrategy[TirValue] = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    single_line_text.filter(lambda text: not ("'" in text and '"' in text)),
)
comments = single_line_text.map(str.strip).filter(bool)
shapes = st.builds(
    TirShape,
    header=st.lists(st.from_regex(r"[a-z]{1,8}", fullmatch=True), min_size=1, max_size=3).map(
        tuple
    ),
    rows=st.just(()),
).flatmap(
    lambda shape: st.builds(
        TirShape,
        header=st.just(shape.header),
        rows=st.lists(
            st.tuples(*[st.floats(allow_nan=False, allow_infinity=False) for _ in shape.header]),
            max_size=5,
        ).map(tuple),
    )
)


@st.composite
def tir_files(draw: st.DrawFn) -> TirFile:
    sections = draw(
        st.dictionaries(section_names, st.dictionaries(names, values, max_size=6), max_size=5)
    )
    all_entries = [(name, key) for name, entries in sections.items() for key in entries]
    chosen = draw(st.lists(st.sampled_from(all_entries), unique=True)) if all_entries else []
    entry_comments = {entry: draw(comments) for entry in chosen}
    shape = draw(st.none() | shapes)
    return TirFile(sections=sections, comments=entry_comments, shape=shape)


@FUZZ_SETTINGS
@given(tir_files())
def test_random_sections_keys_values_and_comments_round_trip(tir: TirFile) -> None:
    again = parse_tir(format_tir(tir))
    expected_order = [name for name in tir.sections]
    if tir.shape is not None and "SHAPE" not in expected_order:
        expected_order.append("SHAPE")
    assert [name for name in again.sections if name != "UNITS"] == expected_order
    assert again.units == {
        "LENGTH": "meter",
        "FORCE": "newton",
        "ANGLE": "radians",
        "MASS": "kg",
        "TIME": "second",
        "PRESSURE": "pascal",
    }
    for name, entries in tir.sections.items():
        assert list(again.sections[name].items()) == list(entries.items()), name
        for key, value in entries.items():
            assert type(again.sections[name][key]) is type(value), (name, key)
    assert again.comments == tir.comments
    assert again.shape == tir.shape
