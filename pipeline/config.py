"""Configuration: ``conf/`` (Hydra) composes into ``params.yaml``; stages read typed sections of it.

The values live in ``conf/`` alone. The configuration dataclasses (``TD7Config``, ``EnvConfig``, ...)
hold types, units and validation, no defaults: ``typed`` builds one from a complete section and
names any key that is missing, unknown or of the wrong type. ``from_conf(cls, "sim.env")`` is that
section as ``conf/`` ships it (with Hydra overrides, e.g. ``["experiment=paper"]``), for code and
tests that want the defaults.

DVC recomposes ``params.yaml`` from ``conf/`` on ``dvc exp run -S key=value``; ``dvc repro`` reads
the committed ``params.yaml`` as it is. ``python -m pipeline.config`` rewrites it from ``conf/`` (and
``--check`` fails if it is stale).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import MissingMandatoryValue, OmegaConfBaseException

from pipeline.errors import ConfigError
from pipeline.io import write_text

ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = ROOT / "conf"
PARAMS_FILE = ROOT / "params.yaml"

T = TypeVar("T")


def compose(overrides: list[str] | None = None, conf_dir: Path = CONF_DIR) -> dict[str, Any]:
    """Compose ``conf/config.yaml`` with Hydra overrides, as DVC does, into a plain dict."""
    # hydra is imported here, not at the top: every stage imports this module, few compose
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = hydra_compose(config_name="config", overrides=list(overrides or []))
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


@functools.lru_cache(maxsize=16)
def _composed(overrides: tuple[str, ...], conf_dir: Path) -> dict[str, Any]:
    return compose(list(overrides), conf_dir)


def shipped(dotted: str = "", overrides: Sequence[str] = (), conf_dir: Path = CONF_DIR) -> Any:
    """Section ``dotted`` (all of it for ``""``) of ``conf/`` composed with ``overrides``, a fresh copy."""
    params = _composed(tuple(overrides), Path(conf_dir))
    return copy.deepcopy(section(params, dotted, conf_dir) if dotted else params)


def overlay(base: dict[str, Any], changes: dict[str, Any] | None) -> dict[str, Any]:
    """``base`` with the nested mapping ``changes`` written over it (lists and other values replace)."""
    out = dict(base)
    for key, value in (changes or {}).items():
        out[key] = overlay(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def from_conf(cls: type[T], dotted: str, overrides: Sequence[str] = (), conf_dir: Path = CONF_DIR) -> T:
    """Typed section ``dotted`` as ``conf/`` ships it (with Hydra ``overrides``): the defaults."""
    return typed(cls, shipped(dotted, overrides, conf_dir), conf_dir, dotted)


def load_params(path: str | Path = PARAMS_FILE) -> dict[str, Any]:
    """The whole ``params.yaml`` as a dict."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(path, "parameter file not found (run `python -m pipeline.config`)")
    with path.open() as f:
        data = yaml.safe_load(f)
    if not isinstance(data, dict):
        raise ConfigError(path, "expected a mapping at the top level")
    return data


def section(params: dict[str, Any], dotted: str, source: str | Path = PARAMS_FILE) -> Any:
    """``params['a']['b']`` for ``dotted='a.b'``, with an error naming the missing key."""
    node: Any = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(source, f"missing configuration key '{dotted}'")
        node = node[part]
    return node


def typed(cls: type[T], values: dict[str, Any] | None, source: str | Path = PARAMS_FILE, where: str = "") -> T:
    """Build dataclass ``cls`` from ``values``; missing and unknown keys and wrong types raise ConfigError.

    Nested dataclass fields are filled recursively. A field with a default (none of the sections
    of ``conf/`` has one) may be left out.
    """
    try:
        schema = OmegaConf.structured(cls)
        merged = OmegaConf.merge(schema, values or {})
        obj = OmegaConf.to_object(merged)
    except MissingMandatoryValue as exc:
        key = ".".join(k for k in (where, str(exc.full_key or "")) if k)
        raise ConfigError(source, f"missing configuration key '{key}'") from None
    except OmegaConfBaseException as exc:
        key = f"{where}.{exc.full_key}" if where and getattr(exc, "full_key", None) else (where or "")
        msg = str(exc).splitlines()[0]
        raise ConfigError(source, f"invalid configuration {key!s}: {msg}".replace(" :", ":")) from None
    assert dataclasses.is_dataclass(obj)
    return obj  # type: ignore[return-value]


def load_typed(cls: type[T], dotted: str, path: str | Path = PARAMS_FILE) -> T:
    """Typed section ``dotted`` of the parameter file."""
    return typed(cls, section(load_params(path), dotted, path), path, dotted)


def dump_params(params: dict[str, Any]) -> str:
    header = "# Generated from conf/ by `python -m pipeline.config`; DVC rewrites it on `dvc exp run`.\n"
    return header + yaml.safe_dump(params, sort_keys=False, default_flow_style=None, width=100)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. agent.lr=1e-4")
    parser.add_argument("--check", action="store_true", help="fail if params.yaml differs from conf/")
    parser.add_argument("--output", type=Path, default=PARAMS_FILE)
    args = parser.parse_args(argv)
    from hydra.errors import HydraException

    try:
        composed = compose(args.overrides)
    except HydraException as exc:
        print(f"error: conf/: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    if args.check:
        current = load_params(args.output)
        if current != composed:
            print(f"{args.output} is out of date with conf/: run `python -m pipeline.config`", file=sys.stderr)
            return 1
        print(f"{args.output} matches conf/")
        return 0
    write_text(dump_params(composed), args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
