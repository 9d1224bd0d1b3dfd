"""Test-wide settings.

Property tests (hypothesis) draw their examples deterministically by default, so that the
README's test command gives the same verdict on every machine and every run; a fuzzer that finds
a new failing input then fails for whoever finds it first, not at random in someone's CI.
``HYPOTHESIS_PROFILE=explore`` draws fresh random examples on each run, to look for new
failures (a failure it finds belongs in the tests as an explicit example).
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

settings.register_profile("default", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


#: Seconds per test of the longest tests (by function name, parameters aside), measured with
#: ``--durations`` on the 2-core machine under load (2026-12-23, ``-n 2 -m "slow or not slow"``
#: with a fresh cache, beside another session's tests; a parametrized entry is per case);
#: every other test counts as :data:`OTHER_S`
#: (the mean of the others), each case of a parametrized one as :data:`CASE_S` (the many cases
#: of the exact-arithmetic and parser tests take milliseconds).
#: Only the order of the run depends on these: the most expensive files start first, so that no
#: long test starts last while the other worker idles. A stale entry costs time, never a verdict.
COST_S: dict[str, float] = {
    "test_certified_design_recertifies_every_pareto_point": 175,  # computes the shared design
    "test_a_killed_design_resumes_and_ends_as_an_uninterrupted_one": 168,  # then reads it
    "test_worstcase_per_point_equals_a_direct_search": 47,
    "test_a_users_two_mode_plant_is_certified_and_above_every_attack": 30,
    "test_a_users_two_mode_plant_is_certified_and_above_every_attack_with_smc": 60,
    "test_a_plant_point_is_searched_and_certified_above_what_the_search_found": 20,
    "test_the_psi_constraint_carries_the_walk_to_dbar_3_and_4": 33,
    "test_finer_windows_reach_dbar_2": 45,
    "test_dispatch_lists_every_method_tried": 42,
    "test_reaches_beyond_the_excursion_fixed_point": 30,
    "test_the_early_stop_saves_the_rounds_that_would_be_discarded": 30,
    "test_no_attack_exceeds_a_certified_bound": 24,
    "test_a_mismatching_model_makes_the_certificate_null": 19,
    "test_the_early_stop_of_the_re_solves_is_as_tight_as_every_re_solve": 19,
    "test_report_loads_cleanly": 18,
    "test_no_adaptation_gives_the_frozen_loop_l1_norm": 17,
    "test_committed_box_bound_covers_the_box_and_its_worst_leaf_recertifies": 16,
    "test_the_report_draws_a_dense_scenario_as_png_alone_as_its_svg_is_never_kept": 16,
    "test_centred_certificate_is_tighter_and_above_every_signal": 15,
    "test_a_full_disk_during_report_leaves_the_previous_report_intact": 15,
    "test_html_is_well_formed_and_holds_every_section": 14,
    "test_real_steps_end_to_end_on_a_short_study": 13,
    "test_user_copies_of_the_design_plant_give_the_same_simulation_and_proofs": 13,
    "test_every_search_method_keeps_what_it_found": 12,
    "test_recheck_rejects_tampered_certificates": 12,
    "test_ctrl_c_on_the_cli_prints_the_completed_points": 11,
    "test_figures_are_not_split_across_pages": 11,
    "test_dense_report_figures_are_sharp": 11,
    "test_warm_certificate_is_rechecked_and_lies_above_the_corners": 10,
    "test_dask_and_local_executors_give_identical_points": 10,
    "test_reading_every_public_name_never_imports_pyplot": 10,
    "test_simulate_command_saves_result_and_figure": 10,
    "test_flint_and_fractions_rechecks_agree_on_real_and_tampered_multipliers": 9,
    "test_worstcase_studies_on_a_short_horizon": 9,
    "test_a_scheduler_lost_mid_sweep_is_one_line_exit_2_and_keeps_the_finished_point": 9,
    "test_sub_box_certificate_lies_above_the_corners": 8,
    "test_simulate_runs_on_the_new_study": 8,
    "test_new_writes_a_study_modes_and_prove_run_on": 7,
    "test_a_strongly_sliding_design_is_certified_below_the_grid": 7,
    "test_the_truth_plants_auto_grid_finds_the_higher_peak": 4,
    "test_a_damaged_library_is_rebuilt_with_one_warning": 7,
    "test_a_simulation_a_search_and_the_certificates_are_bit_identical_in_a_fresh_process": 14,
    "test_an_interrupted_simulation_leaves_no_output": 6,
    "test_dense_report_html_stays_under_the_limit": 8,
    "test_contract_keys": 5,
}
OTHER_S = 0.3
CASE_S = 0.02


#: The BLAS thread variables that one-thread-per-worker sets (OpenBLAS, and OpenMP builds).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
#: The storage LMIs' solver threads (workbench.runtime.threads.VARIABLE), one per worker too.
SOLVER_THREADS = "WORKBENCH_SOLVER_THREADS"


def pytest_configure(config: pytest.Config) -> None:
    """With two or more pytest-xdist workers, one BLAS thread per worker, unless the environment
    already sets one: the workers (started after this hook, with this environment) and the
    processes they start then share the cores without each BLAS spawning a thread per core and
    waiting on the others (measured: the default run 5 % faster on 2 cores). Every verdict must
    hold under either setting: tests/test_reproducibility.py asserts that a simulation, a found
    peak and a certificate of each family have the same bits under the other one."""
    workers = getattr(config.option, "numprocesses", None)
    if isinstance(workers, int) and workers >= 2 and not any(v in os.environ for v in BLAS_THREADS):
        for name in BLAS_THREADS:
            os.environ[name] = "1"
    if isinstance(workers, int) and workers >= 2:  # likewise the LMI batches' solver threads
        os.environ.setdefault(SOLVER_THREADS, "1")


@pytest.hookimpl(trylast=True)  # after ``-m`` has deselected: the costs of what runs
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Run the most expensive test files first, each file's tests in their own order.

    With ``--dist loadfile`` (pyproject's addopts) pytest-xdist hands out whole files, in this
    order, to whichever worker is free: module fixtures are built once, and the long files are
    spread over the workers before the short ones fill the gaps.
    """
    cost: dict[str, float] = {}
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        path = _file(item)
        other = CASE_S if "[" in item.name else OTHER_S
        cost[path] = cost.get(path, 0.0) + COST_S.get(item.name.split("[")[0], other)
        first.setdefault(path, i)
    items.sort(key=lambda item: (-cost[_file(item)], first[_file(item)]))


def _file(item: pytest.Item) -> str:
    return item.nodeid.partition("::")[0]
