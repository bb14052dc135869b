"""The bounded YAML loader of scene and sweep files (framework.safe_yaml)."""

from __future__ import annotations

import pytest

from framework.config import load_scene
from framework.errors import ConfigError
from framework.safe_yaml import (
    MAX_ALIAS_NODES,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    parse_yaml_text,
    read_yaml_file,
    reject_non_finite,
)
from workflows.sweep.spec import load_sweep

#: nine levels of nine aliases: 9^9 = 387 million strings from 600 bytes
BILLION_LAUGHS = "\n".join(
    [
        'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]',
        *(f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)),
    ]
)


def test_duplicate_key_names_the_key_and_both_lines():
    text = "name: a\nseed: 1\nrun: {strain: 1}\nseed: 2\n"
    with pytest.raises(ConfigError, match=r"duplicate key 'seed' \(lines 2 and 4\)"):
        parse_yaml_text(text, "s.yaml")
    nested = "control:\n  type: stress\n  stress: 1\n  stress: 2\n"
    with pytest.raises(ConfigError, match=r"s.yaml: line 4.*'stress' \(lines 3 and 4\)"):
        parse_yaml_text(nested, "s.yaml")


def test_alias_bomb_is_refused_before_it_expands():
    with pytest.raises(ConfigError, match="aliases expand the document by") as error:
        parse_yaml_text(BILLION_LAUGHS, "bomb.yaml")
    assert str(error.value).startswith("bomb.yaml: ")
    # the same bomb inside a custom observer's options, through the scene loader
    with pytest.raises(ConfigError, match="aliases expand"):
        parse_yaml_text(BILLION_LAUGHS + "\nobservers:\n  - {type: custom, options: {x: *a8}}\n",
                        "s.yaml")  # fmt: skip


def test_small_aliases_and_merge_keys_still_work():
    text = "base: &b {kn: 1000.0, mu: 1.0}\nother: *b\nmerged: {<<: *b, mu: 0.5}\n"
    data = parse_yaml_text(text, "s.yaml")
    assert data["other"] == {"kn": 1000.0, "mu": 1.0}
    assert data["merged"] == {"kn": 1000.0, "mu": 0.5}  # an explicit key overrides a merge
    # just under the bound: one alias of a list of MAX_ALIAS_NODES - 1 scalars
    items = ", ".join(["1"] * (MAX_ALIAS_NODES - 1))
    assert len(parse_yaml_text(f"a: &a [{items}]\nb: *a\n", "s.yaml")["b"]) == MAX_ALIAS_NODES - 1
    with pytest.raises(ConfigError, match="aliases expand"):
        parse_yaml_text(f"a: &a [{items}, 1, 1]\nb: *a\n", "s.yaml")


def test_recursive_alias_and_deep_nesting_are_refused():
    with pytest.raises(ConfigError, match="refers to its own anchor"):
        parse_yaml_text("a: &a [1, *a]\n", "s.yaml")
    with pytest.raises(ConfigError, match=f"nested deeper than {MAX_DEPTH}"):
        parse_yaml_text("a: " + "[" * 200 + "]" * 200, "s.yaml")
    # aliases that nest beyond the bound although each level is shallow
    chain = "a0: &a0 [1]\n" + "".join(f"a{k}: &a{k} [[[*a{k - 1}]]]\n" for k in range(1, 25))
    with pytest.raises(ConfigError, match="deeper than"):
        parse_yaml_text(chain, "s.yaml")


@pytest.mark.parametrize(
    "content, message",
    [
        (b"name: caf\xe9\n", r"not UTF-8 text: byte 0xe9 at offset 9 \(line 1\)"),
        ("name: x\nseed: 1\n".encode("utf-16"), "byte 0xff at offset 0"),
        (b"name: x\nseed: \x01\n", "not allowed in YAML text"),
        (b"name: [unclosed\n", r"line 2, column 1: not valid YAML"),
        (b"!!python/object/apply:os.system ['ls']\n", "could not determine a constructor"),
    ],
)
def test_bad_bytes_name_the_file_and_where(tmp_path, content, message):
    path = tmp_path / "scene.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message) as error:
        read_yaml_file(path)
    assert str(error.value).startswith(str(path)) and "\n" not in str(error.value)


def test_utf8_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_bytes(b"\xef\xbb\xbfname: caf\xc3\xa9\n")
    assert read_yaml_file(path) == {"name": "café"}


def test_paths_that_are_not_scene_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        read_yaml_file(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="is a folder"):
        read_yaml_file(tmp_path)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    with pytest.raises(ConfigError, match="more than a scene file may hold"):
        read_yaml_file(big)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="the scene is empty"):
        load_scene(empty)


def test_non_finite_numbers_are_refused_with_their_key():
    with pytest.raises(
        ConfigError, match=r"s.yaml: observers.1.options.scale: nan is not a finite"
    ):
        reject_non_finite({"observers": [{}, {"options": {"scale": float("nan")}}]}, "s.yaml")
    with pytest.raises(ConfigError, match="a key must be a finite number"):
        reject_non_finite({"table": {float("inf"): 1}}, "s.yaml")
    reject_non_finite({"a": [1.0, 2, "inf", None]}, "s.yaml")  # the string 'inf' is no number


def test_one_loader_for_scenes_and_sweeps(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("name: s\nname: t\n")
    with pytest.raises(ConfigError, match=r"duplicate key 'name' \(lines 1 and 2\)"):
        load_sweep(sweep)
    sweep.write_text(BILLION_LAUGHS)
    with pytest.raises(ConfigError, match="aliases expand"):
        load_sweep(sweep)
    sweep.write_text("name: s\nbase: base.yaml\ngrid: {control.stress: [1.0]}\n"
                     "analysis: {transient: 0.0}\n")  # fmt: skip
    (tmp_path / "base.yaml").write_bytes(b"name: \xff\n")
    from workflows.sweep.points import expand

    with pytest.raises(ConfigError, match="base.yaml: not UTF-8"):
        expand(load_sweep(sweep))


@pytest.mark.parametrize(
    "text, where, words",
    [
        ("name: x\ncontrol:\n\ttype: stress\n", "line 3, column 1",
         ["a tab character", "replace the tab with spaces", r"'\ttype: stress'"]),
        ("name: x\ncontrol:\n  type: stress\n   stress: 5\n", "line 4, column 10",
         ["indent this line like the keys above it", "'stress: 5', indented by 3 spaces"]),
        ("name: x\ncontrol:\n  type: stress\n stress: 5\n", "line 4, column 2",
         ["indentation does not match", "'stress: 5', indented by 1 space)"]),
        ("models:\n  - type: a\n   kn: 3\n", "line 3, column 4",
         ["indentation does not match", "'kn: 3', indented by 3 spaces"]),
    ],
)  # fmt: skip
def test_tabs_and_misindented_lines_are_explained_with_the_fix(text, where, words):
    # a user's two common slips: the line and column, what is wrong and the fix, in
    # words, not PyYAML's (token, <block end>, <block mapping start>)
    with pytest.raises(ConfigError) as error:
        parse_yaml_text(text, "s.yaml")
    message = str(error.value)
    assert message.startswith(f"s.yaml: {where}: not valid YAML: "), message
    for word in words:
        assert word in message, f"{word!r} not in {message}"
    for jargon in ("token", "<block", "while scanning", "while parsing"):
        assert jargon not in message, message
