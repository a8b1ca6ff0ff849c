"""The scenarios and jobs of a pipeline config: the default scenario, the one-factor sweeps
around it (the paper's Tables 3-5), a factorial grid and the sensitivity points, and the
evaluation jobs over them (a mixin of runner.pipeline_config.PipelineConfig)."""

from __future__ import annotations

import itertools
from typing import Any

from benchmark.config import EnvConfig
from runner import methods as registry


def json_key(env) -> str:
    """A scenario's identity: its resolved EnvConfig as sorted JSON."""
    import json

    import fieldspec

    return json.dumps(fieldspec.to_dict(EnvConfig.from_mapping(dict(env))), sort_keys=True)


class ScenarioGrid:
    """Scenario and job building over a config's fields (scenario, sweeps, grid, sensitivity,
    methods, seeds, plug-ins, ablations)."""

    def grid_cells(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values, ``{key: value}``, in row-major order."""
        keys = list(self.grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(self.grid[k] for k in keys))]

    def grid_scenario_ids(self) -> list[str]:
        """The scenario id of each grid cell (:meth:`grid_cells` order): an existing scenario's
        (the default, a sweep point) where the cell is the same scenario, else its own."""
        known = {json_key({**self.scenario, **s["env"]}): sid for sid, s in self._base_scenarios().items()}
        ids = []
        for cell in self.grid_cells():
            env = {**self.scenario, **cell}
            ids.append(known.get(json_key(env), "grid-" + "+".join(f"{k}-{v:g}" for k, v in cell.items())))
        return ids

    def _one_factor(self, key: str, values: list, prefix: str, sweep: str) -> dict[str, dict[str, Any]]:
        """Scenarios that change ``key`` alone; the centre value is the default scenario."""
        centre = getattr(EnvConfig.from_mapping(self.scenario), key)
        return {f"{prefix}{key}-{v:g}": {"sweep": sweep, "value": v, "env": {**self.scenario, key: v}}
                for v in values if v != centre}

    def _base_scenarios(self) -> dict[str, dict[str, Any]]:
        out = {"default": {"sweep": "default", "value": None, "env": dict(self.scenario)}}
        if self.only_default_scenario:
            return out
        for key, values in self.sweeps.items():
            out.update(self._one_factor(key, values, "", key))
        return out

    def scenarios(self) -> dict[str, dict[str, Any]]:
        """Scenario id -> ``{"sweep", "value", "env"}``; ``default`` is the centre point; the
        grid's own cells (those that are no sweep point) have sweep ``grid``."""
        out = self._base_scenarios()
        if self.only_default_scenario:
            return out
        for cell, sid in zip(self.grid_cells(), self.grid_scenario_ids()):
            if sid not in out:
                out[sid] = {"sweep": "grid", "value": None, "env": {**self.scenario, **cell}}
        return out

    def sensitivity_scenarios(self) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for entry in ([] if self.only_default_scenario else self.sensitivity.get("sweeps", [])):
            out.update(self._one_factor(entry["key"], entry["values"], "sens-", f"sensitivity:{entry['key']}"))
        return out

    def all_scenarios(self) -> dict[str, dict[str, Any]]:
        return {**self.scenarios(), **self.sensitivity_scenarios()}

    def seeds_for(self, scenario_id: str) -> tuple[int, ...]:
        """Training seeds of a learned method on a scenario: sweep_seeds off the default one."""
        return self.train_seeds if scenario_id == "default" or not self.sweep_seeds else self.sweep_seeds

    def jobs(self) -> list[dict[str, Any]]:
        """One row per evaluation job: method, scenario, seed (heuristics: seed 0 only)."""
        rows = []
        sens_methods = set(self.sensitivity.get("methods", []))
        for scen_id, scen in self.all_scenarios().items():
            sensitivity = scen["sweep"].startswith("sensitivity:")
            swept = scen["sweep"] != "default" and not sensitivity
            for method in self.methods:
                if sensitivity and method not in sens_methods:
                    continue
                trains = registry.BUILTIN[method].trains
                if swept and trains and method not in self.sweep_learners:
                    continue
                seeds = self.seeds_for(scen_id) if trains else (0,)
                rows += [{"method": method, "scenario": scen_id, "seed": s} for s in seeds]
        for name in self.plugin_policies():  # plug-ins: every non-sensitivity scenario, as a heuristic
            rows += [{"method": name, "scenario": s, "seed": 0} for s in self.scenarios()]
        for name in self.learned_plugins():  # learned plug-ins: the default scenario, and the sweeps if listed
            swept = name in self.sweep_learners
            rows += [{"method": name, "scenario": sid, "seed": s} for sid in self.scenarios()
                     if sid == "default" or swept for s in self.seeds_for(sid)]
        for name in self.variants():  # ablation variants: the default scenario, every training seed
            rows += [{"method": name, "scenario": "default", "seed": s} for s in self.train_seeds]
        return rows
