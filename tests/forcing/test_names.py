"""What a thickness variable holds, from the user's word, its name or its cell_methods."""

from __future__ import annotations

import pytest

from floedem.errors import InputError
from floedem.forcing.names import thickness_kind


@pytest.mark.parametrize(
    ("name", "attrs", "declared", "kind"),
    [
        ("sithick", {}, None, "thickness"),
        ("HI", {}, None, "volume_per_area"),
        ("sivol", {"cell_methods": "area: mean where sea_ice"}, None, "volume_per_area"),
        ("hi", {}, "thickness", "thickness"),
        ("h", {"cell_methods": "area: time: mean where sea_ice"}, None, "thickness"),
        ("h", {"cell_methods": "area: mean where  sea time: mean"}, None, "volume_per_area"),
    ],
)
def test_kind_from_word_name_or_cell_methods(name, attrs, declared, kind) -> None:
    assert thickness_kind(name, attrs, declared, "file x") == kind


def test_an_ambiguous_name_or_a_wrong_word_is_refused() -> None:
    with pytest.raises(InputError, match=r"file x: .*thickness_kind='thickness'"):
        thickness_kind("sea_ice_thickness", {"cell_methods": "time: mean"}, None, "file x")
    with pytest.raises(InputError, match=r"thickness kind 'mean'; allowed thickness"):
        thickness_kind("hi", {}, "mean", "file x")
