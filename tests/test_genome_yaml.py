"""Genome YAML read by libyaml's parser gives what the pure-Python parser gives.

:func:`morphogen.genome_yaml.read_yaml` composes a file once with libyaml (PyYAML's
wheels have it) and constructs its data from that tree; a file libyaml refuses is read
again by the Python parser, whose error names the fault. Both must agree on every
genome the project holds: the data, and the line of every node (errors name lines).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from morphogen import genome_yaml
from morphogen.errors import GenomeError

ROOT = Path(__file__).resolve().parents[1]
FILES = [*sorted((ROOT / "genomes").glob("*.yaml")),
         *sorted((ROOT / "tests" / "data").rglob("*.yaml"))]


def _lines(node: yaml.Node) -> list[tuple[str, int, int]]:
    out = [(type(node).__name__, node.start_mark.line, node.start_mark.column)]
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            out += _lines(key) + _lines(value)
    elif isinstance(node, yaml.SequenceNode):
        for item in node.value:
            out += _lines(item)
    return out


def test_pyyaml_has_libyaml_and_the_reader_uses_it():
    assert yaml.__with_libyaml__
    assert issubclass(genome_yaml._LibyamlStrictLoader, yaml.CSafeLoader)


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_both_parsers_read_a_genome_alike(path):
    text = path.read_text()
    fast = genome_yaml._parsed(text, genome_yaml._LibyamlStrictLoader)
    slow = genome_yaml._parsed(text, genome_yaml.StrictSafeLoader)
    assert fast[0] == slow[0]
    assert _lines(fast[1]) == _lines(slow[1])
    assert genome_yaml.read_yaml(path)[0] == slow[0]


def test_a_file_libyaml_refuses_is_named_in_the_python_parser_s_words(tmp_path):
    path = tmp_path / "tabs.yaml"
    path.write_text("dimensions: 3\ndevelopment:\n\tlimits: {}\n")
    with pytest.raises(GenomeError, match=r"line 3, column 1: .*\(indent with spaces, not tabs\)"):
        genome_yaml.read_yaml(path)


def test_duplicate_keys_are_refused_by_either_parser(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("dimensions: 3\ndimensions: 2\n")
    message = r"line 2.*duplicate key 'dimensions' \(first on line 1\)"
    with pytest.raises(GenomeError, match=message):
        genome_yaml.read_yaml(path)
    for loader in (genome_yaml._LibyamlStrictLoader, genome_yaml.StrictSafeLoader):
        with pytest.raises(yaml.constructor.ConstructorError, match="duplicate key"):
            genome_yaml._parsed(path.read_text(), loader)
