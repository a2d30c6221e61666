"""models.motion.seeds: the seed files the project ships, and their refusals."""

from __future__ import annotations

import pytest

from models.errors import InputError
from models.motion.genome import from_hex
from models.motion.seeds import FORMAT, Seeds, shipped_seeds


def test_the_demo_seed_file_names_its_command_and_holds_distinct_genomes():
    seeds = shipped_seeds("demo")
    assert "tools.demo_seeds" in seeds.made_by and "commit" in seeds.made_by
    assert len(set(seeds.genomes)) == len(seeds.genomes) >= 1
    for g in seeds.genomes:
        assert from_hex(g).shape == (416,)


def test_a_seed_file_round_trips():
    seeds = Seeds(("8" * 104, "0" * 104), "by hand")
    assert Seeds.from_dict(seeds.to_dict()) == seeds


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"genomes": ["8" * 104]}, "format"),
        ({"format": FORMAT, "genomes": []}, "list its genomes"),
        ({"format": FORMAT, "genomes": [7]}, r"genomes\[0\]"),
        ({"format": FORMAT, "genomes": ["8"]}, "104 digits"),
    ],
)
def test_a_bad_seed_file_is_refused(data, words):
    with pytest.raises(InputError, match=words):
        Seeds.from_dict(data)


def test_an_unknown_shipped_seed_file_is_refused():
    with pytest.raises(InputError, match="no shipped seed file 'nope'"):
        shipped_seeds("nope")
