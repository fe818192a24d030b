"""Any Gymnasium environment with a Discrete action space (`task: {kind: gymnasium, id: ...}`):
a trial is an episode, the observation's named components are what layers see.

    config    GymnasiumTask: the env, its observation's components, what a success is
    binning   the observation as named components and their bins, every value checked
    envs      making the env, the vector env of a block of seeds, an agent's view of an env
    run       one learner on a block of seeds, all stepping in one vector env
    kernel    the runner's loop over its runs around the compiled rule (core/kernels.py)
    film      `mlrl render`: an episode through the env's own rgb_array frames
    returns   the summary's table of episode returns
    figures   return and steps per episode and the success rate, mean over seeds with bands

It is the kind that views a user's own env (`own_env_view`): MLRLAgent (mlrl_cli/tasks/agent.py)
bins such an env's observations by it. `KIND` is what the registry hands out; naming the kind makes its env once (to read its spaces),
its methods import the runner, figures and tables when called.
"""
from __future__ import annotations

from functools import partial

from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.errors import ConfigError
from mlrl_cli.tasks.gymnasium.config import (CURVE_WINDOW, POMDP_REPORT_INPUTS, RATE,
                                             STEPS_WINDOW, TRIAL, GymnasiumTask)
from mlrl_cli.tasks.kind import TaskKind


class Gymnasium(TaskKind):
    name = "gymnasium"
    config_model = GymnasiumTask
    rate = RATE
    trial = TRIAL
    measures = ("return", "steps")   # Sutton & Barto judge the cliff walk by the return
    # (Fig. 6.4), the mountain car by the steps per episode (Fig. 10.2)
    defaults = {"seeds": 10, "trials": 500, "summary_window": 50}  # choice: a quick first run
    figure_stems = ("episode_return*", "episode_steps*", "success_rate*", "exact_levels*",
                    "steps_against_swept*")
    curve_windows = (CURVE_WINDOW, STEPS_WINDOW)
    report_inputs = POMDP_REPORT_INPUTS   # the classic POMDPs' runs, if given

    def components(self, config) -> tuple[str, ...]:
        return self.binning(config).names

    def binning(self, config):
        """The observation's components (ValueError first if the env's actions are not
        Discrete: no learner of this kind could act in it)."""
        from mlrl_cli.tasks.gymnasium.binning import Observation
        from mlrl_cli.tasks.gymnasium.envs import env_spaces
        from mlrl_cli.tasks.kind import n_actions

        observation_space, action_space = env_spaces(config.task)
        try:
            actions = n_actions(action_space)
        except ValueError as e:
            raise ValueError(f"task.id {config.task.id!r}: {e}") from None
        return Observation(observation_space, config.task.observation, actions)

    def check(self, config) -> None:
        observation = self.binning(config)
        for name, learner in config.learners.items():
            if not isinstance(learner, TDLearnerConfig):
                continue
            for k, layer in enumerate(learner.layers):
                for c, n in layer.inputs.items():
                    wrong = observation.check_bins(c, n)
                    if wrong:
                        raise ValueError(f"learners.{name}.layers.{k}.inputs.{c}: {wrong}")
                    wrong = observation.check_bins(c, n, layer.tilings)
                    if wrong:
                        raise ValueError(f"learners.{name}.layers.{k}.tilings: {wrong}")

    def evaluation_config(self, config, max_steps: int | None):
        """`max_steps` as the episodes' time limit; without it the task's (the config's
        max_episode_steps, else the env's registered one), refused if there is none."""
        task = config.task
        if max_steps is not None:
            task = task.model_copy(update={"max_episode_steps": max_steps})
        elif task.max_episode_steps is None and self._registered_limit(task) is None:
            raise ConfigError(f"--max-steps: {task.id} has no step limit (nor has "
                              "task.max_episode_steps), and a greedy policy may loop forever: "
                              "give one, e.g. --max-steps 200")
        return config.model_copy(update={"task": task})

    @staticmethod
    def _registered_limit(task) -> int | None:
        """The env's registered limit, read as every command makes the env (envs.env_spec)."""
        from mlrl_cli.tasks.gymnasium.envs import registered_limit

        try:
            return registered_limit(task)
        except ValueError as e:
            raise ConfigError(str(e)) from None

    def prepare(self, points, out, console) -> None:
        """The env modules a run imported from its config's folder or the working directory,
        kept in the results folder (their config.yaml's folder: found there wherever the
        folder goes)."""
        from mlrl_cli.tasks.modules import keep_local_modules

        names = {m.partition(".")[0] for p in points for m in p.config.task.modules()}
        try:
            keep_local_modules(sorted(names), out)
        except ValueError as e:
            raise ConfigError(str(e)) from None

    def warm_up(self, configs) -> None:
        from mlrl_cli.core.spec import TDLearnerConfig

        learners = [ln for c in configs if c.engine == "numba" for ln in c.learners.values()
                    if isinstance(ln, TDLearnerConfig)]
        if learners:
            from mlrl_cli.tasks.gymnasium.kernel import warm_up

            warm_up(learners)

    def run_unit(self, config, learner, seeds, on_trials=None, start=None):
        from mlrl_cli.tasks.gymnasium.run import run_unit

        return run_unit(config, learner, seeds, on_trials, start)

    def agent_view(self, task, fields, features, stream=None, env=None):
        from mlrl_cli.tasks.gymnasium.envs import agent_view, make_env

        return agent_view(env if env is not None else make_env(task), task.observation,
                          features, stream)

    def own_env_observation(self, observation, source):
        from pydantic import TypeAdapter, ValidationError

        from mlrl_cli.errors import ConfigError
        from mlrl_cli.schema import format_validation_error

        adapter = TypeAdapter(GymnasiumTask.model_fields["observation"].annotation)
        try:
            return adapter.dump_python(adapter.validate_python(observation), mode="json")
        except ValidationError as e:
            raise ConfigError(format_validation_error(source, e)) from None

    def own_env_view(self, env, observation, features):
        from pydantic import TypeAdapter

        from mlrl_cli.tasks.gymnasium.envs import agent_view

        spec = TypeAdapter(GymnasiumTask.model_fields["observation"].annotation)
        return agent_view(env, spec.validate_python(observation), features)

    def results(self, res):
        from mlrl_cli.tasks.gymnasium.returns import EpisodeResults

        return EpisodeResults.read(res)

    def figures(self, res, point, tail, out, formats):
        """The return per episode and the success rate, CURVE_WINDOW-episode moving averages,
        and the steps per episode (STEPS_WINDOW, a log axis)."""
        windows = {"episode_return": CURVE_WINDOW, "episode_steps": STEPS_WINDOW,
                   "success_rate": CURVE_WINDOW}
        jobs = {f"{stem}{tail}": partial(self.draw_figure, stem, res, point, window,
                                         out / f"{stem}{tail}", formats)
                for stem, window in windows.items()}
        if getattr(res, "exact", None) is not None:   # a classic POMDP (mlrl_cli.pomdp)
            jobs[f"exact_levels{tail}"] = partial(self.draw_figure, "exact_levels", res.exact,
                                                  out / f"exact_levels{tail}", formats)
        return jobs

    def sweep_figures(self, res, out, formats):
        """The steps per episode of the first summary window against the last swept field, a
        line per value of the others (Sutton & Barto's Fig. 12.10), if its values are numbers."""
        if not all(isinstance(p[-1], (int, float)) and not isinstance(p[-1], bool)
                   for p in res.runs):
            return {}
        return {"steps_against_swept": partial(self.draw_figure, "steps_against_swept", res,
                                               out / "steps_against_swept", formats)}

    def summary_extras(self, res):
        from mlrl_cli.tasks.gymnasium.returns import summary_extras

        return summary_extras(res)

    def load_report(self, folders):
        from mlrl_cli.tasks.gymnasium.pomdp_report import load

        return load(folders)

    def report(self, loaded, fig_root, md_dir, draw, console=None):
        """The classic POMDPs' section (tasks/gymnasium/pomdp_report.py): exact values of the
        learners' final greedy policies and the verdicts of two claims; none without results."""
        from mlrl_cli.tasks.gymnasium.pomdp_report import report

        return report(loaded)

    def train_tables(self, out):
        """A classic POMDP's exact levels and its learners' final policies valued exactly
        (tasks/gymnasium/levels.py); none for another env."""
        from mlrl_cli.tasks.gymnasium.levels import console_table, read_exact

        ex = read_exact(out)
        return [] if ex is None else [console_table(ex)]

    def render(self, config, seed, policy, out, max_time):
        """The env's own rgb_array frames of one episode (mlrl_cli.tasks.gymnasium.film)."""
        from mlrl_cli.tasks.gymnasium.film import film

        return film(config.task, seed, policy, out, max_time)


KIND = Gymnasium()
