"""The whole L9 study through the graph: trials, Taguchi analysis, confirmation run,
offline checks, and the files in the study folder.  No argparse, no ROS imports.

Outputs (folder ``out``): ``trials.csv`` (the ``pneu taguchi`` layout plus a
``settled`` column that the reader ignores), ``study.json``, ``report.md``,
``main-effects.png``, and each trial's files (see :mod:`.doe_runner`).
"""
from __future__ import annotations

import csv
import json
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .doe_checks import (Confirmation, FactorialCheck, OfflineComparison, compare_with_offline,
                         factorial_check, to_plain)
from ..model.closed_loop import StepScenario as Scenario
from .doe_runner import run_trial, run_trials
from .doe_trials import Progress, TrialPlan, TrialResult, unfinished
from .doe_worker_pool import WorkerPool

FACTOR_NAMES = ('P1', 'P2', 'P3', 'P4')


@dataclass(frozen=True)
class StudyConfig:
    """What to run.

    :param out: the study folder (created if missing).
    :param params: base parameters: a preset name or YAML path; the L9 sizes replace
        its four size parameters.
    :param scenario: the step of every run.
    :param jobs: graphs in parallel, >= 1.
    :param trials: L9 trial numbers to run (1-9), None for all nine; a subset gives
        no analysis (the design is incomplete).
    :param confirm: run the confirmation at the predicted optimum.
    :param factorial: run the 81-combination offline check.
    :param composed: each graph's nodes in one process (``pneu launch --composed``);
        False: one process per node (``pneu doe --processes``).
    :param per_trial_process: a composed graph in a child process of its own per
        trial, not in the long-lived worker (the path before issue 12, kept as
        the benchmark's baseline).
    """

    out: Path
    params: str = 'paper'
    scenario: Scenario = field(default_factory=Scenario)
    jobs: int = 1
    trials: tuple[int, ...] | None = None
    confirm: bool = True
    factorial: bool = True
    composed: bool = True
    per_trial_process: bool = False


@dataclass(frozen=True)
class StudyResult:
    """Everything the study found; ``to_dict()`` is ``study.json``.

    :param analysis: the Taguchi analysis, None when the design is incomplete.
    :param paper_settling_time_s: the paper's Table IV response per L9 trial [s].
    :param complete: all nine trials ran.
    :param failures: one line per failed run.
    :param notes: caveats for the reader (censored trials, skipped stages).
    """

    base_params: str
    scenario: Scenario
    trials: tuple[TrialResult, ...]
    offline: tuple[OfflineComparison, ...]
    paper_settling_time_s: tuple[float, ...]
    analysis: Any
    confirmation: Confirmation | None
    factorial: FactorialCheck | None
    complete: bool
    failures: tuple[str, ...]
    notes: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """No run failed (the confirmation included)."""
        return not self.failures

    def to_dict(self) -> dict[str, Any]:
        out = {name: to_plain(getattr(self, name)) for name in (
            'base_params', 'scenario', 'trials', 'offline', 'paper_settling_time_s',
            'confirmation', 'factorial', 'complete', 'failures', 'notes')}
        out['analysis'] = self.analysis.to_dict() if self.analysis is not None else None
        return out


def plan_l9(base, numbers: Sequence[int] | None = None) -> list[TrialPlan]:
    """The L9 trials (Table III = pyDOE3's L9 order) as plans on ``base``.

    The levels are Table III as the level table holds it (:func:`.sizes.paper_trials`,
    which the option checks use too), not pyDOE3's array, which is the same one
    (tested): pyDOE3's import (scipy.stats, 1.5-8 s on the loaded 2-core machine) is
    then paid in the analysis' warm-up thread while the graphs run, not before the
    first trial.

    :param base: ``PlantParams`` whose sizes the levels replace.
    :param numbers: trial numbers 1-9 to keep, None for all.
    """
    from .sizes import paper_trials, sized_params

    plans = []
    for number, row in enumerate(paper_trials(), start=1):
        if numbers is None or number in numbers:
            levels = tuple(int(level) for level in row)
            plans.append(TrialPlan(f'trial-{number}', levels,
                                   sized_params(base, levels, f'trial-{number}').to_dict(),
                                   number))
    return plans


def _paper_responses() -> tuple[float, ...]:
    from .table_csv import paper_table_iv_path, read_taguchi_csv
    return tuple(runs[0] for runs in read_taguchi_csv(paper_table_iv_path()).responses)


def _confirm(config: StudyConfig, base, analysis, trials: Sequence[TrialResult],
             pool: WorkerPool | None) -> tuple[Confirmation, TrialPlan | None, TrialResult | None]:
    from .sizes import sized_params

    prediction = analysis.prediction
    levels = tuple(prediction.levels)
    common = dict(levels=levels, predicted_s=prediction.response,
                  predicted_from_sn_s=prediction.response_from_sn)
    if prediction.trial_in_design is not None:
        # Lock-step runs are deterministic: rerunning a trial would record the same bag.
        trial = next(t for t in trials if t.number == prediction.trial_in_design)
        return Confirmation(**common, measured_s=trial.response_s, settled=trial.settled,
                            error_s=trial.response_s - prediction.response,
                            source=f'trial {trial.number} of the design'), None, None
    plan = TrialPlan('confirmation', levels, sized_params(base, levels, 'confirmation').to_dict())
    result = run_trial(config.out, plan, config.scenario, config.composed, pool=pool)
    if not result.ok:
        return Confirmation(**common, measured_s=None, settled=False, error_s=None,
                            source='graph run', failure=result.error), plan, result
    return Confirmation(**common, measured_s=result.response_s, settled=result.settled,
                        error_s=result.response_s - prediction.response,
                        source='graph run'), plan, result


def run_study(config: StudyConfig, on_progress: Callable[[Progress], None] | None = None,
              plans: Sequence[TrialPlan] | None = None,
              on_stage: Callable[[str], None] = lambda text: None,
              pool: WorkerPool | None = None) -> StudyResult:
    """Run (or resume) the study and write its files.

    :param plans: the trials to run instead of :func:`plan_l9`'s (tests); each must
        be an L9 trial (``number`` set) for the analysis to use it.
    :param on_stage: told in words what starts next (for the command's stderr).
    :param pool: the worker of the composed graphs (the caller's, started early and
        closed by it); None: a pool of ``config.jobs`` lanes for this call.
    """
    from ..model.params import load_params

    config.out.mkdir(parents=True, exist_ok=True)
    if pool is None:
        with WorkerPool(config.jobs) as own:
            return run_study(config, on_progress, plans, on_stage, own)
    uses_pool = config.composed and not config.per_trial_process
    if uses_pool:
        # its start-up (seconds) overlaps the planning's imports (pyDOE3: seconds)
        pool.prestart(unfinished(config.out, trial_keys(config, plans)))
    base = load_params(config.params)
    plans = list(plans) if plans is not None else plan_l9(base, config.trials)
    # the worker serves the trials and then the confirmation run
    return _run_study(config, base, plans, on_progress, on_stage, pool if uses_pool else None)


def _import_the_analysis(base) -> None:
    """Import what the analysis and its plot need and load the offline check's compiled
    loop (a 10 ms run of ``base``); a failure here is met again (and reported) where
    they are used."""
    try:
        from matplotlib.backends import backend_agg    # noqa: F401

        from ..model.closed_loop import simulate_batch
        from . import main_effects_plot, taguchi   # noqa: F401
        simulate_batch([base], Scenario(0.01, 0.01))
    except Exception:   # noqa: BLE001
        pass


def trial_keys(config: StudyConfig, plans: Sequence[TrialPlan] | None = None) -> list[str]:
    """The file keys of the trials ``config`` (or ``plans``) will run, before planning."""
    return ([plan.key for plan in plans] if plans is not None else
            [f'trial-{n}' for n in (config.trials or range(1, 10))])


def _run_study(config: StudyConfig, base, plans: list[TrialPlan],
               on_progress: Callable[[Progress], None] | None,
               on_stage: Callable[[str], None], pool: WorkerPool | None) -> StudyResult:
    # the analysis' imports (statsmodels, scipy.stats, matplotlib: seconds) while the
    # graphs run in other processes, not after them
    warm = threading.Thread(target=_import_the_analysis, args=(base,), name='doe-imports',
                            daemon=True)
    warm.start()
    params_by_key = {plan.key: plan.params for plan in plans}
    compared: dict[str, OfflineComparison] = {}

    def compare(trial: TrialResult) -> None:
        (compared[trial.key],) = compare_with_offline(config.out, [trial], params_by_key,
                                                      config.scenario)

    # each trial's offline comparison as soon as its bag is in, on a thread of its own
    # (the job goes on to its next graph), while the graphs run in other processes: not
    # all of them after the last graph (0.9 s)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix='doe-offline') as offline_work:
        trials = run_trials(config.out, plans, config.scenario, config.jobs, on_progress,
                            composed=config.composed, pool=pool,
                            per_trial_process=config.per_trial_process,
                            after_trial=lambda trial: offline_work.submit(compare, trial))
    warm.join()
    from .taguchi import analyse_taguchi

    failures = [f'{t.key}: {t.error}' for t in trials if not t.ok]
    notes = [f'{t.key} did not settle within {config.scenario.duration_s:g} s: its response is '
             f'censored at the run duration (a lower bound)' for t in trials if t.ok and not t.settled]
    numbers = sorted(t.number for t in trials if t.ok and t.number is not None)
    complete = numbers == list(range(1, 10))
    analysis = confirmation = factorial = None
    if complete:
        by_number = {t.number: t for t in trials if t.number is not None}
        ordered = [by_number[n] for n in range(1, 10)]
        analysis = analyse_taguchi([t.levels for t in ordered], [t.response_s for t in ordered],
                                   factor_names=FACTOR_NAMES)
        if config.confirm:
            on_stage('confirmation run at the predicted optimum')
            confirmation, plan, result = _confirm(config, base, analysis, ordered, pool)
            if result is not None:
                params_by_key[plan.key] = plan.params
                trials.append(result)
                if not result.ok:
                    failures.append(f'confirmation: {result.error}')
        if config.factorial:
            on_stage('full-factorial check: 81 offline runs')
            factorial = factorial_check(base, analysis.optimal_levels, config.scenario)
    else:
        notes.append('the design is incomplete (' + (
            f'trials {", ".join(str(n) for n in numbers) or "none"} of 9 ran'
            ) + '): no Taguchi analysis, confirmation or factorial check')
    on_stage('offline simulation of the same sizes')
    offline = _offline_comparisons(config, trials, params_by_key, compared)
    for comparison in offline:
        if not comparison.equal:
            failures.append(f'{comparison.key}: graph and offline simulation differ '
                            f'(settling gap {comparison.settling_gap_s} s, position gap '
                            f'{comparison.max_position_gap_m:.3g} m)')
    result = StudyResult(str(config.params), config.scenario, tuple(trials), tuple(offline),
                         _paper_responses(), analysis, confirmation, factorial, complete,
                         tuple(failures), tuple(notes))
    write_outputs(config.out, result)
    return result


def _offline_comparisons(config: StudyConfig, trials: Sequence[TrialResult],
                         params_by_key: dict[str, Any],
                         compared: dict[str, OfflineComparison]) -> list[OfflineComparison]:
    """:func:`compare_with_offline` of every successful trial, in trial order: those
    ``compared`` already as their graphs ended, the rest (resumed trials, the
    confirmation, a comparison that failed then) now."""
    rest = [t for t in trials if t.ok and t.key not in compared]
    by_key = dict(compared)
    by_key.update((c.key, c) for c in compare_with_offline(config.out, rest, params_by_key,
                                                           config.scenario))
    return [by_key[t.key] for t in trials if t.ok]


def write_outputs(folder: Path, result: StudyResult) -> None:
    """``trials.csv``, ``study.json``, ``report.md`` and (with an analysis) the plot."""
    from .doe_report import format_study_report

    with open(folder / 'trials.csv', 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(['trial', *FACTOR_NAMES, 'settling_time_s', 'settled'])
        for trial in result.trials:
            if trial.ok and trial.number is not None:
                writer.writerow([trial.number, *trial.levels, repr(trial.response_s),
                                 int(trial.settled)])
    (folder / 'study.json').write_text(json.dumps(result.to_dict(), indent=2,
                                                  allow_nan=False) + '\n')
    (folder / 'report.md').write_text(format_study_report(result), encoding='utf-8')
    if result.analysis is not None:
        from .main_effects_plot import plot_main_effects
        plot_main_effects(result.analysis, folder / 'main-effects.png')
