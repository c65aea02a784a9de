"""Configuration files (TOML) as validated models: the strict base of every model, and reading a file so that
every way it can be unusable is one :class:`ConfigError` that names the file and the key.

The shipped files live in ``config/``; the models' defaults are the same values, so that the library also works
without them (tests check that the two agree).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from casecoord.config.base import ConfigError


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _config_problem(path: Path, err: Any) -> str:
    where = ".".join(str(p) for p in err["loc"])
    message = err["msg"].removeprefix("Value error, ")
    return f"{path}: {where}: {message}" if where else f"{path}: {message}"


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file as a dict; every way it can be unusable is a :class:`ConfigError` that names the file."""
    try:
        if path.is_dir():
            raise ConfigError(f"{path}: a folder, not a TOML file")
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file (TOML is UTF-8; byte {exc.start} is not)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def load_model(path: Path, model: type[BaseModel]) -> BaseModel:
    """A TOML file validated as ``model``; every problem a :class:`ConfigError` line naming the file and field."""
    raw = read_toml(path)
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError("\n".join(_config_problem(path, err) for err in exc.errors())) from None


def one_line(exc: ValidationError) -> str:
    """A pydantic error on one line: field: problem; ..."""
    return "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg'].removeprefix('Value error, ')}"
                     for e in exc.errors())
