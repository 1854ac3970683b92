"""Hydra override grammar -> Optuna distributions.

`key=interval(a,b)` is a float, `key=range(a,b[,step])` an int (or a stepped float), a
choice (`a,b,c` or `choice(a,b,c)`) categorical; `tag(log, ...)` makes an interval or
range log-scaled. Anything else is a fixed override given to every trial.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import ChoiceSweep, IntervalSweep, Override, RangeSweep
from optuna.distributions import (BaseDistribution, CategoricalDistribution, FloatDistribution,
                                  IntDistribution)

from config_error import ConfigError


@dataclass
class SearchSpace:
    distributions: Dict[str, BaseDistribution] = field(default_factory=dict)
    prefixes: Dict[str, str] = field(default_factory=dict)  # name -> "+"/"++" for added keys
    fixed: List[str] = field(default_factory=list)  # overrides every trial gets unchanged

    def overrides(self, params: Dict[str, Any]) -> List[str]:
        """The job's overrides for one trial's sampled params."""
        return self.fixed + [f"{self.prefixes[k]}{k}={format_value(v)}" for k, v in params.items()]

    def grid(self) -> Dict[str, list]:
        """The grid sampler's search space; intervals have no grid."""
        out = {}
        for name, d in self.distributions.items():
            if isinstance(d, CategoricalDistribution):
                out[name] = list(d.choices)
            elif isinstance(d, IntDistribution) and not d.log:
                out[name] = list(range(d.low, d.high + 1, d.step))
            else:
                raise ConfigError(f"hydra.sweeper.sampler.name=grid: {name} is an interval or log range, "
                                  "which has no grid; use choice(...) or range(...)")
        return out


def format_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    if isinstance(v, str) and any(c in v for c in " ,()[]{}=:'\""):
        return "'" + v.replace("\\", "\\\\").replace("'", "\\'") + "'"  # Hydra's quoted string
    return str(v)


def distribution(override: Override) -> BaseDistribution:
    value = override.value()
    key = override.get_key_element()
    log = "log" in getattr(value, "tags", set())
    if isinstance(value, ChoiceSweep):
        if log:
            raise ConfigError(f"{key}: tag(log, ...) applies to interval and range, not choice")
        return CategoricalDistribution(list(value.list))
    if isinstance(value, RangeSweep):
        values = list(value.range())  # Hydra's range excludes stop, like Python's; Optuna's high includes it
        if not values:
            raise ConfigError(f"{key}=range({value.start},{value.stop},{value.step}): the range is empty")
        if all(isinstance(x, int) for x in (value.start, value.stop, value.step)):
            return IntDistribution(values[0], values[-1], log=log, step=1 if log else value.step)
        if log:
            raise ConfigError(f"{key}: a log range needs integer bounds; use tag(log, interval(a,b))")
        return FloatDistribution(values[0], values[-1], step=float(value.step))
    if isinstance(value, IntervalSweep):
        if not value.start < value.end:
            raise ConfigError(f"{key}=interval({value.start},{value.end}): the low end must be below the high")
        if log and value.start <= 0:
            raise ConfigError(f"{key}: a log interval needs a low end above 0, got {value.start}")
        return FloatDistribution(float(value.start), float(value.end), log=log)
    raise ConfigError(f"{key}: unsupported sweep {override.input_line!r}")


def parse(arguments: List[str], config_loader=None) -> SearchSpace:
    """Overrides from the command line and from hydra.sweeper.params, in Hydra's grammar."""
    parser = OverridesParser.create(config_loader=config_loader)
    space = SearchSpace()
    for override in parser.parse_overrides(arguments):
        key = override.get_key_element()
        name = key.lstrip("+")
        # as everywhere in Hydra, a later override of a key replaces an earlier one
        space.distributions.pop(name, None)
        space.fixed = [f for f in space.fixed if f.split("=", 1)[0].lstrip("+") != name]
        if override.is_sweep_override():
            space.distributions[name] = distribution(override)
            space.prefixes[name] = key[: len(key) - len(name)]
        else:
            space.fixed.append(f"{key}={override.get_value_element_as_str()}")
    return space
