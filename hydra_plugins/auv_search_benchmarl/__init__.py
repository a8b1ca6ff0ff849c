"""Hydra's way in for BenchMARL's command line: ``python -m benchmarl.run task=auv_search/auv_search``.

Hydra imports every module of the ``hydra_plugins`` namespace package at start-up; this
plugin adds the task's YAML (``runner/benchmarl_conf``) to Hydra's search path and registers
the tasks with BenchMARL (:func:`runner.benchmarl_task.register`), as BenchMARL's own tasks
are registered when it is imported.
"""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin


class AUVSearchSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        search_path.append(provider="auv-search-bench", path="pkg://runner.benchmarl_conf")
        try:
            import runner.benchmarl_task  # noqa: F401 - registers the tasks with BenchMARL
        except ImportError:  # BenchMARL is an optional extra
            pass
