import pytest

from casecoord.config.base import ConfigError
from casecoord.config.field import FieldConfig, load_field_config
from casecoord.config.retrieval import RetrievalConfig, load_retrieval_config
from tests.support import CONFIG


def test_shipped_config_files_equal_the_defaults():
    assert load_field_config(CONFIG / "field.toml") == FieldConfig()
    assert load_retrieval_config(CONFIG / "retrieval.toml") == RetrievalConfig()


def test_missing_default_file_gives_defaults(tmp_path, monkeypatch):
    monkeypatch.setenv("CASECOORD_CONFIG", str(tmp_path))
    assert load_field_config() == FieldConfig()
    assert load_retrieval_config() == RetrievalConfig()


def test_bad_value_names_file_and_key(tmp_path):
    path = tmp_path / "retrieval.toml"
    path.write_text('[retrieval]\ncost = "median"\nmax_cost = -3\n')
    with pytest.raises(ConfigError) as info:
        load_retrieval_config(path)
    text = str(info.value)
    assert f"{path}: retrieval.cost:" in text
    assert f"{path}: retrieval.max_cost:" in text


def test_unknown_key_and_broken_toml(tmp_path):
    path = tmp_path / "field.toml"
    path.write_text("[field]\nlenght = 5400\n")
    with pytest.raises(ConfigError, match=r"field\.lenght: Extra inputs"):
        load_field_config(path)
    path.write_text("[field\n")
    with pytest.raises(ConfigError, match=str(path)):
        load_field_config(path)


def test_field_regions():
    f = FieldConfig().field
    assert f.region(-2300, 0) == "defence/centre"
    assert f.region(0, 1400) == "midfield/left"
    assert f.region(2300, -1400) == "attack/right"
    assert f.inside(2700, -1800) and not f.inside(2701, 0)
