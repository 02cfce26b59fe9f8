"""Conformance corpus: BehaviorTree.CPP v4 trees run tick by tick in both engines.

Every case uses only BT.CPP built-in nodes plus the two scripted leaves that
both runners implement:

* ``<Act name="LABEL:SCRIPT"/>``: a stateful action; SCRIPT over ``R S F``.
* ``<Cond name="LABEL:SCRIPT"/>``: a condition; SCRIPT over ``S F``.

Each call (onStart/onRunning, or the condition tick) returns
``SCRIPT[min(k, len - 1)]`` where ``k`` counts that leaf's calls over the whole
run.  ``pins`` says which BT.CPP semantics the case pins.

Timing cases (Sleep, Delay, Timeout) run on BT.CPP's wall-clock timers with
``period_ms`` of real time between ticks; their deadlines fall at least 50 ms
away from any tick time.  dora-bt runs these nodes on the robot's simulated
clock, which advances ``period_ms`` per tick.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    name: str
    xml: str
    ticks: int
    period_ms: int = 0
    pins: str = ""


def tree(body: str, subtrees: dict[str, str] | None = None, main: str = "Main") -> str:
    """Wrap ``body`` as the main tree (plus optional subtrees) in a v4 document.

    With subtrees, ``main_tree_to_execute`` names the main tree; a single tree
    is left without it (BT.CPP then runs the only tree).
    """
    if not subtrees:
        return (
            f'<root BTCPP_format="4"><BehaviorTree ID="{main}">{body}'
            f"</BehaviorTree></root>"
        )
    parts = [f'<BehaviorTree ID="{main}">{body}</BehaviorTree>']
    parts += [f'<BehaviorTree ID="{k}">{v}</BehaviorTree>' for k, v in subtrees.items()]
    return (
        f'<root BTCPP_format="4" main_tree_to_execute="{main}">'
        + "".join(parts)
        + "</root>"
    )


def A(label: str, script: str, **attrs: str) -> str:
    """A scripted stateful action, with optional pre/post condition attributes."""
    extra = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f'<Act name="{label}:{script}"{extra}/>'


def C(label: str, script: str, **attrs: str) -> str:
    """A scripted condition, with optional pre/post condition attributes."""
    extra = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f'<Cond name="{label}:{script}"{extra}/>'


CASES: list[Case] = [
    # ------------------------------------------------------------------ Sequence
    Case(
        "sequence_not_reactive",
        tree(f"<Sequence>{C('a', 'S')}{A('b', 'RRS')}{A('c', 'S')}</Sequence>"),
        4,
        pins="Sequence remembers its running child: the condition before it is not "
        "re-ticked while b runs (py_trees' Sequence(memory=False) would re-tick it), "
        "and a tick after SUCCESS restarts from the first child.",
    ),
    Case(
        "sequence_failure_restarts",
        tree(f"<Sequence>{A('a', 'S')}{A('b', 'RFR')}{A('c', 'S')}</Sequence>"),
        3,
        pins="Sequence FAILURE resets the child index, so the next tick starts again "
        "at the first child (and c is never reached).",
    ),
    Case(
        "sequence_all_skipped",
        tree(
            f'<Sequence>{A("a", "S", _skipIf="true")}'
            f'<AlwaysSuccess _skipIf="true"/></Sequence>'
        ),
        2,
        pins="A Sequence whose children are all skipped returns SKIPPED (no py_trees "
        "equivalent); tickOnce passes SKIPPED up as the root status.",
    ),
    # -------------------------------------------------------- SequenceWithMemory
    Case(
        "sequence_with_memory_resumes_failed_child",
        tree(
            f"<SequenceWithMemory>{A('a', 'S')}{A('b', 'FS')}{A('c', 'S')}"
            f"</SequenceWithMemory>"
        ),
        3,
        pins="SequenceWithMemory does not reset on FAILURE: the next tick resumes at "
        "the child that failed (a is not re-run); py_trees' memory sequence restarts.",
    ),
    Case(
        "sequence_with_memory_wakeup_reticks_root",
        tree(
            f"<ReactiveSequence>{C('c', 'S')}<SequenceWithMemory>{C('a', 'S')}"
            f"{A('b', 'RRS')}</SequenceWithMemory></ReactiveSequence>"
        ),
        3,
        pins="When a SequenceWithMemory child succeeds in the tick it started, it "
        "returns RUNNING and emits a wake-up: tickOnce re-ticks the whole root at "
        "once, so the reactive condition c is ticked twice in the first tick_once.",
    ),
    # ------------------------------------------------------- ReactiveSequence
    Case(
        "reactive_sequence_halts_running_child",
        tree(f"<ReactiveSequence>{C('c', 'SSFS')}{A('a', 'R')}</ReactiveSequence>"),
        4,
        pins="ReactiveSequence re-ticks its condition every tick and halts the "
        "RUNNING action when the condition fails; the action restarts (onStart) "
        "when the condition succeeds again.",
    ),
    Case(
        "reactive_sequence_restarts_completed_actions",
        tree(f"<ReactiveSequence>{A('a', 'SSR')}{A('b', 'R')}</ReactiveSequence>"),
        4,
        pins="When a later child is RUNNING, ReactiveSequence resets every other "
        "child, so the completed action a is restarted every tick; when a itself "
        "turns RUNNING the running b is halted.",
    ),
    Case(
        "reactive_sequence_skipped_child",
        tree(
            f'<Sequence><Script code="k:=0"/><ReactiveSequence>'
            f'<Script code="k += 1"/>{A("a", "S", _skipIf="k == 2")}{A("b", "RRRS")}'
            f"</ReactiveSequence></Sequence>"
        ),
        4,
        pins="A skipped child of a ReactiveSequence is passed over (neither success "
        "nor failure); the completed a is reset while b runs, so its _skipIf is "
        "evaluated again every tick.",
    ),
    # ----------------------------------------------------------------- Fallback
    Case(
        "fallback_not_reactive",
        tree(f"<Fallback>{C('a', 'F')}{A('b', 'RF')}{A('c', 'RS')}</Fallback>"),
        4,
        pins="Fallback remembers its running child: the failed condition is not "
        "re-ticked while b/c run, and a tick after SUCCESS restarts at a.",
    ),
    Case(
        "fallback_all_fail_restarts",
        tree(f"<Fallback>{A('a', 'F')}<AlwaysFailure/>{A('b', 'FS')}</Fallback>"),
        3,
        pins="Fallback fails after the last child fails and starts again at the "
        "first child on the next tick.",
    ),
    Case(
        "fallback_skipif_composite",
        tree(
            f'<Sequence><Script code="skip:=true"/><Fallback>'
            f'<Sequence _skipIf="skip">{A("a", "S")}</Sequence>{A("b", "FS")}'
            f"</Fallback></Sequence>"
        ),
        2,
        pins="_skipIf on a composite inside a Fallback: the skipped Sequence is "
        "passed over (neither success nor failure) and the Fallback moves on to b; "
        "py_trees has no SKIPPED status.",
    ),
    Case(
        "fallback_all_skipped_then_sequence",
        tree(
            f'<Sequence><RunOnce><Script code="n:=0"/></RunOnce><Fallback>'
            f'<Sequence _skipIf="true">{A("a", "S")}</Sequence>'
            f'{A("b", "FS", _skipIf="n == 0")}</Fallback>'
            f'<Script code="n += 1"/></Sequence>'
        ),
        3,
        pins="A Fallback whose children are all skipped is SKIPPED, and a Sequence "
        "treats a SKIPPED child as passed (not as failure), continuing to the next "
        "child; once b is no longer skipped its FAILURE fails the Sequence.",
    ),
    # -------------------------------------------------------- ReactiveFallback
    Case(
        "reactive_fallback_priority_halts_action",
        tree(f"<ReactiveFallback>{C('c', 'FFSF')}{A('a', 'R')}</ReactiveFallback>"),
        4,
        pins="ReactiveFallback re-ticks the higher-priority condition every tick; "
        "when it succeeds the running action is halted and the fallback succeeds.",
    ),
    Case(
        "reactive_fallback_halts_later_child",
        tree(
            f"<ReactiveFallback>{A('a', 'FRRS')}{A('b', 'R')}</ReactiveFallback>"
        ),
        4,
        pins="When an earlier child of a ReactiveFallback turns RUNNING, the running "
        "later child is halted.",
    ),
    Case(
        "reactive_fallback_skipped_children",
        tree(
            f'<Sequence><ReactiveFallback>{C("a", "S", _skipIf="true")}'
            f'<AlwaysSuccess _skipIf="true"/></ReactiveFallback>'
            f'<ReactiveFallback>{C("b", "S", _skipIf="true")}{A("c", "RF")}'
            f"</ReactiveFallback></Sequence>"
        ),
        3,
        pins="A ReactiveFallback whose children are all skipped is SKIPPED (the "
        "Sequence passes over it); skipped children are passed over, neither "
        "success nor failure.",
    ),
    # ----------------------------------------------------------------- Parallel
    Case(
        "parallel_default_needs_all_success",
        tree(f"<Parallel>{C('c', 'S')}{A('a', 'RRS')}</Parallel>"),
        4,
        pins="Parallel defaults (success_count=-1, failure_count=1): all children "
        "must succeed, so it stays RUNNING while the action runs even though the "
        "condition succeeded; completed children are not re-ticked.",
    ),
    Case(
        "parallel_success_count_1_stops_early",
        tree(f'<Parallel success_count="1">{C("c", "S")}{A("a", "R")}</Parallel>'),
        2,
        pins="Parallel checks its thresholds after each child: with "
        "success_count=1 a succeeding first child ends the Parallel before the "
        "second child is ever ticked.",
    ),
    Case(
        "parallel_success_count_1_halts_running",
        tree(
            f'<Parallel success_count="1">{A("a", "RRS")}{A("b", "RS")}</Parallel>'
        ),
        3,
        pins="With success_count=1, the first child to succeed halts the other "
        "running children.",
    ),
    Case(
        "parallel_failure_count_2",
        tree(
            f'<Parallel success_count="1" failure_count="2">'
            f'{A("a", "F")}{A("b", "RF")}{A("c", "R")}</Parallel>'
        ),
        3,
        pins="failure_count=2: one failure keeps the Parallel RUNNING; the second "
        "failure ends it with FAILURE and halts the running child.",
    ),
    Case(
        "parallel_fails_when_success_impossible",
        tree(
            f'<Parallel failure_count="3">{A("a", "F")}{A("b", "R")}{A("c", "R")}'
            f"</Parallel>"
        ),
        2,
        pins="Parallel fails as soon as success_count can no longer be reached "
        "(default: all must succeed), before failure_count failures and before the "
        "other children are ticked.",
    ),
    Case(
        "parallel_negative_thresholds",
        tree(
            f'<Parallel success_count="-2" failure_count="-1">'
            f'{A("a", "RS")}{A("b", "RRS")}{A("c", "F")}</Parallel>'
        ),
        4,
        pins="Negative thresholds count from the number of children (N+t+1): "
        "success_count=-2 of 3 needs 2 successes, failure_count=-1 needs all 3 "
        "to fail.",
    ),
    Case(
        "parallel_skipped_counts_as_success",
        tree(
            f"<Parallel>{C('c', 'S')}{A('a', 'R', _skipIf='true')}</Parallel>"
        ),
        2,
        pins="With success_count=-1 skipped children count towards success.",
    ),
    # -------------------------------------------------------------- ParallelAll
    Case(
        "parallel_all_runs_all_to_completion",
        tree(
            f'<ParallelAll>{A("a", "F")}{A("b", "RS")}'
            f'{A("c", "RRS")}</ParallelAll>'
        ),
        4,
        pins="ParallelAll keeps ticking the other children after a failure and "
        "decides only when all have completed; failures >= max_failures "
        "(default 1) is FAILURE.",
    ),
    Case(
        "parallel_all_max_failures_2",
        tree(
            f'<ParallelAll max_failures="2">{A("a", "F")}{A("b", "RS")}'
            f"</ParallelAll>"
        ),
        3,
        pins="ParallelAll with fewer failures than max_failures succeeds.",
    ),
    Case(
        "parallel_all_max_failures_0",
        tree(f'<ParallelAll max_failures="0">{A("a", "S")}{C("b", "S")}</ParallelAll>'),
        2,
        pins="ParallelAll compares failures >= max_failures, so max_failures=0 "
        "returns FAILURE even when every child succeeds.",
    ),
    Case(
        "parallel_all_negative_max_failures",
        tree(
            f'<ParallelAll max_failures="-1">{A("a", "F")}{A("b", "RF")}'
            f'{A("c", "RS")}</ParallelAll>'
        ),
        3,
        pins="A negative max_failures counts from the number of children "
        "(-1: all must fail for FAILURE).",
    ),
    # --------------------------------------------------------------- IfThenElse
    Case(
        "if_then_else_3_condition_latched",
        tree(f"<IfThenElse>{C('c', 'SF')}{A('a', 'RS')}{A('b', 'RS')}</IfThenElse>"),
        4,
        pins="IfThenElse evaluates the condition once and is not reactive: while "
        "the chosen branch runs the condition is not re-ticked; FAILURE selects "
        "the else branch.",
    ),
    Case(
        "if_then_else_2_false_fails",
        tree(f"<IfThenElse>{C('c', 'FS')}{A('a', 'S')}</IfThenElse>"),
        2,
        pins="IfThenElse with 2 children returns FAILURE when the condition fails.",
    ),
    Case(
        "if_then_else_running_condition",
        tree(f"<IfThenElse>{A('c', 'RF')}{A('a', 'S')}{A('b', 'RS')}</IfThenElse>"),
        3,
        pins="A RUNNING condition makes IfThenElse RUNNING; the condition is "
        "ticked again until it completes.",
    ),
    # -------------------------------------------------------------- WhileDoElse
    Case(
        "while_do_else_3_switches_branch",
        tree(f"<WhileDoElse>{C('c', 'SSFS')}{A('a', 'R')}{A('b', 'R')}</WhileDoElse>"),
        4,
        pins="WhileDoElse re-ticks the condition every tick and halts the running "
        "branch when the condition flips.",
    ),
    Case(
        "while_do_else_2_halts_on_false",
        tree(f"<WhileDoElse>{C('c', 'SF')}{A('a', 'R')}</WhileDoElse>"),
        3,
        pins="WhileDoElse with 2 children returns FAILURE when the condition fails "
        "and halts the running do-branch.",
    ),
    # ------------------------------------------------------------------- Switch
    Case(
        "switch2_int_variable",
        tree(
            '<Sequence><Script code="v:=2"/><SetBlackboard value="2" output_key="m"/>'
            f'<Switch2 variable="{{v}}" case_1="1" case_2="2">'
            f"{C('a', 'S')}{C('b', 'S')}{C('d', 'S')}</Switch2>"
            f'<Switch2 variable="{{m}}" case_1="1" case_2="2.0">'
            f"{C('e', 'S')}{C('f', 'S')}{C('g', 'S')}</Switch2></Sequence>"
        ),
        1,
        pins="Switch2 matches an integer key set by a Script against the case "
        "strings, and a string '2' set by SetBlackboard matches case '2.0' "
        "numerically.",
    ),
    Case(
        "switch3_string_variable",
        tree(
            """<Sequence><Script code="v:='go'"/>"""
            '<Switch3 variable="{v}" case_1="stop" case_2="2" case_3="go">'
            f"{C('a', 'S')}{C('b', 'S')}{A('c', 'RF')}{C('d', 'S')}</Switch3></Sequence>"
        ),
        2,
        pins="Switch3 matches a string variable exactly and returns the selected "
        "child's status.",
    ),
    Case(
        "switch3_double_matches_integer_prefix",
        tree(
            '<Sequence><Script code="v:=2.5"/>'
            '<Switch3 variable="{v}" case_1="2.9" case_2="2.5" case_3="2">'
            f"{C('a', 'S')}{C('b', 'S')}{C('c', 'S')}{C('d', 'S')}</Switch3></Sequence>"
        ),
        1,
        pins="Switch compares as strings, then as integers parsed from the leading "
        "digits (std::from_chars), then as reals: 2.5 ('2.500000') matches "
        "case_1='2.9' because both parse to the integer 2.",
    ),
    Case(
        "switch4_default_and_missing_variable",
        tree(
            '<Sequence><Script code="v:=7"/>'
            '<Switch4 variable="{v}" case_1="1" case_2="2" case_3="3" case_4="4">'
            f"{C('a', 'S')}{C('b', 'S')}{C('c', 'S')}{C('d', 'S')}{C('e', 'S')}"
            "</Switch4>"
            '<Switch4 variable="{nokey}" case_1="1" case_2="2" case_3="3" case_4="4">'
            f"{C('f', 'S')}{C('g', 'S')}{C('h', 'S')}{C('i', 'S')}{C('j', 'S')}"
            "</Switch4></Sequence>"
        ),
        1,
        pins="No matching case runs the last (default) child; a variable key that "
        "does not exist also selects the default.",
    ),
    Case(
        "switch5_variable_change_halts_branch",
        tree(
            '<Sequence><Script code="n:=0"/><ReactiveSequence>'
            '<Script code="n += 1"/>'
            '<Switch5 variable="{n}" case_1="1" case_2="2" case_3="3" case_4="x" '
            'case_5="y">'
            f"{A('a', 'R')}{A('b', 'R')}{A('c', 'RS')}{C('d', 'S')}{C('e', 'S')}"
            f"{A('z', 'R')}</Switch5></ReactiveSequence></Sequence>"
        ),
        5,
        pins="When the Switch variable changes, the previously running branch is "
        "halted before the new branch is ticked; a value without a case goes to "
        "the default branch (and halts the running case).",
    ),
    Case(
        "switch6_float_and_string_cases",
        tree(
            """<Sequence><Script code="v:=3.0; w:='six'"/>"""
            '<Switch6 variable="{v}" case_1="a" case_2="b" case_3="c" case_4="3" '
            'case_5="3.0" case_6="e">'
            f"{C('a', 'S')}{C('b', 'S')}{C('c', 'S')}{C('d', 'S')}{C('e', 'S')}"
            f"{C('f', 'S')}{C('g', 'S')}</Switch6>"
            '<Switch6 variable="{w}" case_1="1" case_2="2" case_3="3" case_4="4" '
            'case_5="5" case_6="six">'
            f"{C('h', 'S')}{C('i', 'S')}{C('j', 'S')}{C('k', 'S')}{C('l', 'S')}"
            f"{C('m', 'S')}{C('n', 'F')}</Switch6></Sequence>"
        ),
        1,
        pins="A double variable 3.0 ('3.000000') matches the numeric case '3' "
        "before '3.0'; a string variable matches case_6; cases are tried in order.",
    ),
    # ----------------------------------------------------------------- Inverter
    Case(
        "inverter_statuses",
        tree(f"<Inverter>{A('a', 'RSF')}</Inverter>"),
        4,
        pins="Inverter passes RUNNING through and swaps SUCCESS/FAILURE.",
    ),
    Case(
        "inverter_passes_skipped",
        tree(
            f'<Fallback><Inverter>{C("a", "S", _skipIf="true")}</Inverter>'
            f"{C('b', 'F')}</Fallback>"
        ),
        1,
        pins="Inverter over a skipped child returns SKIPPED (not inverted), so the "
        "Fallback moves on and fails with b.",
    ),
    # ---------------------------------------------------- ForceSuccess/Failure
    Case(
        "force_success_and_failure",
        tree(
            f"<Sequence><ForceSuccess>{A('a', 'RF')}</ForceSuccess>"
            f"<ForceFailure>{A('b', 'S')}</ForceFailure></Sequence>"
        ),
        3,
        pins="ForceSuccess/ForceFailure pass RUNNING through and replace any "
        "completed status.",
    ),
    Case(
        "force_failure_in_fallback",
        tree(
            f'<Fallback><ForceSuccess>{C("x", "S", _skipIf="true")}</ForceSuccess>'
            f"<ForceFailure>{A('a', 'S')}</ForceFailure>"
            f"<ForceSuccess>{C('b', 'F')}</ForceSuccess></Fallback>"
        ),
        2,
        pins="ForceSuccess over a skipped child is SKIPPED, not SUCCESS, so the "
        "Fallback goes on; ForceFailure over a success makes it try the next "
        "child; ForceSuccess over a failing condition succeeds.",
    ),
    # ----------------------------------------------------- RetryUntilSuccessful
    Case(
        "retry_ran_then_failed_retries_same_tick",
        tree(
            f'<RetryUntilSuccessful num_attempts="3">{A("a", "RFRFRS")}'
            f"</RetryUntilSuccessful>"
        ),
        4,
        pins="When a child that was RUNNING fails, RetryUntilSuccessful restarts it "
        "within the same tick (onStart called right after the failure).",
    ),
    Case(
        "retry_sync_failure_wakeup",
        tree(
            f"<ReactiveSequence>{C('c', 'S')}"
            f'<RetryUntilSuccessful num_attempts="3">{C("a", "FFS")}'
            f"</RetryUntilSuccessful></ReactiveSequence>"
        ),
        2,
        pins="A child that fails in the tick it started makes RetryUntilSuccessful "
        "return RUNNING with a wake-up: the root is re-ticked inside the same "
        "tick_once, so the reactive condition c is ticked before every attempt.",
    ),
    Case(
        "retry_exhausted",
        tree(
            f'<Sequence><RetryUntilSuccessful num_attempts="2">{A("a", "RF")}'
            f"</RetryUntilSuccessful>{A('b', 'S')}</Sequence>"
        ),
        3,
        pins="After num_attempts failures RetryUntilSuccessful fails; the attempt "
        "counter resets for the next activation.",
    ),
    Case(
        "retry_infinite",
        tree(
            f'<RetryUntilSuccessful num_attempts="-1">{A("a", "RFRFRFRS")}'
            f"</RetryUntilSuccessful>"
        ),
        5,
        pins="num_attempts=-1 retries forever until the child succeeds.",
    ),
    # ------------------------------------------------------------------- Repeat
    Case(
        "repeat_loops_within_tick",
        tree(f'<Repeat num_cycles="3">{A("a", "RSS")}</Repeat>'),
        3,
        pins="Repeat restarts a child that succeeded after RUNNING within the same "
        "tick; synchronous successes re-tick through the wake-up; it succeeds "
        "after num_cycles successes.",
    ),
    Case(
        "repeat_wakeup_reticks_root",
        tree(
            f"<ReactiveSequence>{C('c', 'S')}"
            f'<Repeat num_cycles="3">{C("a", "S")}</Repeat>{A("b", "RS")}'
            f"</ReactiveSequence>"
        ),
        3,
        pins="Each synchronous success of Repeat's child returns RUNNING with a "
        "wake-up, so tickOnce re-ticks the root and the reactive condition c is "
        "ticked before every cycle; each RUNNING return makes the "
        "ReactiveSequence halt the running b (tick 1), which then restarts.",
    ),
    Case(
        "repeat_failure_and_infinite",
        tree(f'<Repeat num_cycles="-1">{A("a", "RSRSF")}</Repeat>'),
        5,
        pins="num_cycles=-1 repeats until the child fails; FAILURE ends the Repeat "
        "at once.",
    ),
    Case(
        "repeat_halt_resets_count",
        tree(
            f"<ReactiveFallback>{C('c', 'FFSF')}"
            f'<Repeat num_cycles="3">{A("a", "RSRSRSRS")}</Repeat></ReactiveFallback>'
        ),
        6,
        pins="Halting a Repeat (its higher-priority sibling succeeded) resets the "
        "cycle count: 3 new successes are needed after the halt.",
    ),
    # -------------------------------------------------- KeepRunningUntilFailure
    Case(
        "keep_running_until_failure",
        tree(f"<KeepRunningUntilFailure>{A('a', 'SSRF')}</KeepRunningUntilFailure>"),
        5,
        pins="KeepRunningUntilFailure turns SUCCESS into RUNNING (resetting the "
        "child, which restarts next tick) and returns FAILURE on failure.",
    ),
    # ------------------------------------------------------------------ RunOnce
    Case(
        "run_once_then_skip",
        tree(
            f"<Sequence><RunOnce>{A('a', 'RS')}</RunOnce>{C('b', 'S')}</Sequence>"
        ),
        4,
        pins="RunOnce (then_skip=true) runs its child to completion once and is "
        "SKIPPED ever after, which the Sequence passes over.",
    ),
    Case(
        "run_once_no_skip_repeats_status",
        tree(
            f'<Sequence><RunOnce then_skip="false">{A("a", "F")}</RunOnce>'
            f"{C('b', 'S')}</Sequence>"
        ),
        3,
        pins="RunOnce then_skip=false returns the child's first completed status "
        "forever without ticking it again.",
    ),
    Case(
        "run_once_root_skipped",
        tree(f"<RunOnce>{A('a', 'S')}</RunOnce>"),
        3,
        pins="A RunOnce root becomes SKIPPED after its first run; tickOnce reports "
        "SKIPPED as the root status.",
    ),
    # ------------------------------------------------------------- Precondition
    Case(
        "precondition_if_else",
        tree(
            '<Sequence><Script code="k:=0"/><ReactiveSequence>'
            '<Script code="k += 1"/>'
            f'<Precondition if="k == 1" else="SUCCESS">{A("a", "RRS")}</Precondition>'
            f'<Precondition if="k &gt; 1">{A("b", "R")}</Precondition>'
            "</ReactiveSequence></Sequence>"
        ),
        4,
        pins="Precondition evaluates `if` only while its child is idle: once the "
        "child runs the condition is ignored until the child completes; a false "
        "condition returns `else` (SUCCESS here, so the sequence goes on to b).",
    ),
    Case(
        "precondition_default_else_and_skipped",
        tree(
            f'<Sequence><Fallback><Precondition if="1 &gt; 2">{A("a", "S")}'
            f"</Precondition>{C('b', 'S')}</Fallback>"
            f'<Precondition if="false" else="SKIPPED">{A("c", "S")}</Precondition>'
            f"{C('d', 'S')}</Sequence>"
        ),
        2,
        pins="A false Precondition returns FAILURE by default (the Fallback tries "
        "b) and else='SKIPPED' makes the Sequence pass over it; the child is "
        "never ticked.",
    ),
    Case(
        "precondition_latch_survives_halt",
        tree(
            '<Sequence><RunOnce><Script code="k:=0"/></RunOnce><ReactiveSequence>'
            f'<Script code="k += 1"/>{C("c", "SFS")}'
            f'<Precondition if="k == 1">{A("a", "R")}</Precondition>'
            "</ReactiveSequence></Sequence>"
        ),
        3,
        pins="Precondition's 'child running' latch is not cleared when it is "
        "halted, so after the halt its child is restarted even though `if` is "
        "now false.",
    ),
    # ------------------------------------------------------------------ Timeout
    Case(
        "timeout_halts_running_child",
        tree(
            f'<Sequence><Timeout msec="150">{A("a", "R")}</Timeout>'
            '<Script code="done:=1"/></Sequence>'
        ),
        4,
        100,
        pins="Timeout's timer halts the running child between ticks 1 and 2 "
        "(recorded in tick 2) and the next tick returns FAILURE; the timer's "
        "wake-up stays pending, so after the restart in tick 3 the root is "
        "re-ticked at once (a ticked twice). dora-bt runs this on the simulated "
        "clock.",
    ),
    Case(
        "timeout_child_finishes_in_time",
        tree(
            f'<Fallback><Timeout msec="250">{A("a", "RRS")}</Timeout>'
            f"{A('b', 'S')}</Fallback>"
        ),
        4,
        100,
        pins="A Timeout child that completes before msec returns its status and "
        "the timer is cancelled; the next activation starts a fresh timer. "
        "dora-bt runs this on the simulated clock.",
    ),
    Case(
        "timeout_in_fallback_then_alternative",
        tree(
            f'<Fallback><Timeout msec="150">{A("a", "R")}</Timeout>'
            f"{A('b', 'R')}</Fallback>"
        ),
        4,
        100,
        pins="After the timeout FAILURE the Fallback starts b, and the pending "
        "wake-up from the timer re-ticks the root in the same tick_once (b ticked "
        "twice). dora-bt runs this on the simulated clock.",
    ),
    # -------------------------------------------------------------------- Delay
    Case(
        "delay_then_child",
        tree(
            f'<Sequence><Delay delay_msec="150">{A("a", "RS")}</Delay>'
            f"{A('b', 'R')}</Sequence>"
        ),
        4,
        100,
        pins="Delay returns RUNNING without ticking its child until delay_msec has "
        "passed; the timer's wake-up then re-ticks the root in the same tick_once "
        "(a ticked twice). dora-bt runs this on the simulated clock.",
    ),
    # -------------------------------------------------------------------- Sleep
    Case(
        "sleep_then_action",
        tree(f'<Sequence><Sleep msec="150"/>{A("a", "RRS")}</Sequence>'),
        4,
        100,
        pins="Sleep is RUNNING until msec has passed; its wake-up re-ticks the root "
        "in the tick it completes (a ticked twice). dora-bt runs this on the "
        "simulated clock.",
    ),
    Case(
        "reactive_sequence_restarts_sleep",
        tree(f'<ReactiveSequence><Sleep msec="50"/>{A("a", "R")}</ReactiveSequence>'),
        4,
        100,
        pins="A completed Sleep in a ReactiveSequence is reset when a later child "
        "runs; the wake-up re-ticks the root, which restarts the Sleep and halts "
        "a, every tick. dora-bt runs this on the simulated clock.",
    ),
    # ------------------------------------------------------------------- Leaves
    Case(
        "always_success_failure",
        tree(
            f"<Sequence><Fallback><AlwaysFailure/><AlwaysSuccess/></Fallback>"
            f"<Inverter><AlwaysFailure/></Inverter>{A('a', 'S')}</Sequence>"
        ),
        2,
        pins="AlwaysSuccess/AlwaysFailure are synchronous leaves returning their "
        "status every tick.",
    ),
    Case(
        "script_and_script_condition",
        tree(
            """<Sequence><Script code="x:=3; y:=x*2; s:='ab'; t:=s..'c'; """
            """big:=(y &gt; 5) ? 'yes' : 'no'; flag:=true"/>"""
            '<ScriptCondition code="y == 6 &amp;&amp; flag"/>'
            '<Fallback><ScriptCondition code="x &lt; 0"/>'
            '<Script code="x += 1"/></Fallback>'
            f"{C('a', 'S')}</Sequence>"
        ),
        2,
        pins="Script assigns ints (x, true as 1), doubles (arithmetic), strings and "
        "concatenations; ScriptCondition returns SUCCESS/FAILURE from its "
        "expression; x += 1 keeps x an integer.",
    ),
    Case(
        "set_blackboard_literal_and_copy",
        tree(
            '<Sequence><SetBlackboard value="42" output_key="x"/>'
            '<SetBlackboard value="hello" output_key="s"/>'
            '<Script code="d:=1.5"/><SetBlackboard value="{d}" output_key="y"/>'
            '<SetBlackboard value="43" output_key="x"/>'
            '<ScriptCondition code="x == 43"/>'
            """<Script code="z := s .. ' world'"/>"""
            f"{C('a', 'S')}</Sequence>"
        ),
        1,
        pins="SetBlackboard stores a literal value as a string ('43', overwriting "
        "'42'), copies a numeric entry given as {key} with its type, and scripts "
        "compare the string with a number numerically.",
    ),
    # --------------------------------------------------------- pre-conditions
    Case(
        "failure_if_runs_on_failure_script",
        tree(
            '<Sequence><Script code="f:=1; post:=0; always:=0"/>'
            + A(
                "a",
                "S",
                _failureIf="f == 1",
                _onFailure="post := 2",
                _onSuccess="post := 1",
                _post="always += 1",
            )
            + "</Sequence>"
        ),
        2,
        pins="_failureIf true returns FAILURE without calling the leaf, and the "
        "post-conditions still run (_onFailure and _post).",
    ),
    Case(
        "success_if_on_composite",
        tree(
            '<Sequence><Script code="go:=1; out:=0"/>'
            f'<Sequence _successIf="go == 1" _onSuccess="out := 5">{A("a", "F")}'
            f"</Sequence>{A('b', 'S')}</Sequence>"
        ),
        1,
        pins="_successIf on a composite returns SUCCESS without ticking its "
        "children, and runs _onSuccess.",
    ),
    Case(
        "preconditions_only_when_idle",
        tree(
            '<Sequence><Script code="k:=0"/><ReactiveSequence>'
            '<Script code="k += 1"/>'
            + A("a", "RRS", _failureIf="k == 2")
            + "</ReactiveSequence></Sequence>"
        ),
        4,
        pins="_failureIf/_successIf/_skipIf are evaluated only when the node is "
        "idle: k == 2 while a is RUNNING does not fail it.",
    ),
    Case(
        "precondition_order",
        tree(
            '<Sequence><Script code="r1:=0; r2:=0"/>'
            "<ForceSuccess>"
            + A(
                "a",
                "S",
                _failureIf="true",
                _successIf="true",
                _skipIf="true",
                _onFailure="r1 := 1",
                _onSuccess="r1 := 2",
            )
            + "</ForceSuccess>"
            + A("b", "F", _successIf="true", _skipIf="true", _onSuccess="r2 := 2")
            + A("c", "F", _skipIf="true", _while="false")
            + C("d", "S")
            + "</Sequence>"
        ),
        1,
        pins="Pre-conditions are checked in the order _failureIf, _successIf, "
        "_skipIf, _while: the first true one decides.",
    ),
    Case(
        "while_false_when_idle_skips",
        tree(
            '<Sequence><Script code="go:=false"/>'
            + A("a", "S", _while="go")
            + C("b", "S")
            + "</Sequence>"
        ),
        1,
        pins="_while false on an idle node skips it without a tick.",
    ),
    Case(
        "while_halts_running_node",
        tree(
            '<Sequence><Script code="k:=0; h:=0"/><ReactiveSequence>'
            '<Script code="k += 1"/>'
            + A("a", "R", _while="k &lt; 3", _onHalted="h := k")
            + "</ReactiveSequence></Sequence>"
        ),
        3,
        pins="_while turning false while the node is RUNNING halts it (onHalted "
        "and _onHalted run) and returns SKIPPED, so the ReactiveSequence succeeds.",
    ),
    Case(
        "while_on_composite",
        tree(
            '<Sequence><RunOnce><Script code="k:=0"/></RunOnce><ReactiveSequence>'
            '<Script code="k += 1"/>'
            f'<Sequence _while="k &lt; 3">{A("a", "S")}{A("b", "R")}</Sequence>'
            "</ReactiveSequence></Sequence>"
        ),
        4,
        pins="_while on a running Sequence halts its running child when the "
        "condition turns false (the Sequence is SKIPPED, the ReactiveSequence "
        "succeeds); on the idle Sequence a false _while skips it without ticking.",
    ),
    Case(
        "on_halted_composite_halted_by_parent",
        tree(
            '<Sequence><Script code="h:=0"/><ReactiveFallback>'
            f"{C('c', 'FS')}"
            f'<Sequence _onHalted="h += 1">{A("a", "S")}{A("b", "R")}</Sequence>'
            "</ReactiveFallback></Sequence>"
        ),
        2,
        pins="_onHalted runs when a running composite is halted by its parent "
        "(h=1), and again when halt_tree() halts every node at the end (h=2).",
    ),
    Case(
        "on_halted_at_halt_tree",
        tree(
            '<Sequence _onHalted="h += 1"><Script code="h:=0; g:=0"/>'
            + C("a", "S", _onHalted="g += 1")
            + "</Sequence>"
        ),
        1,
        pins="halt_tree() halts the root and then every node again: _onHalted "
        "scripts run even on idle nodes, and the root's runs twice (h=2, g=1).",
    ),
    Case(
        "post_counts_completions",
        tree(
            '<Sequence><Script code="n:=0; s:=0; f:=0"/>'
            "<KeepRunningUntilFailure>"
            + A(
                "a",
                "RSSF",
                _post="n := s * 10 + f",
                _onSuccess="s += 1",
                _onFailure="f += 1",
            )
            + "</KeepRunningUntilFailure></Sequence>"
        ),
        4,
        pins="_onSuccess/_onFailure run on each completion (not while RUNNING) and "
        "_post runs after them (n = 21 at the end).",
    ),
    # ---------------------------------------------------------------- SubTree
    Case(
        "subtree_port_remapping",
        tree(
            '<Sequence><Script code="v:=5"/>'
            '<SubTree ID="Double" inp="{v}" out="{res}" greeting="hello" '
            'out2="{greet}"/>'
            f"{C('a', 'S')}</Sequence>",
            {
                "Double": (
                    """<Sequence><Script code="out := inp * 2; out2 := greeting .. '!'; """
                    """local := 1"/></Sequence>"""
                )
            },
        ),
        1,
        pins="SubTree {key} remapping reads and writes the parent's entries, a "
        "literal attribute becomes a string entry of the subtree, and unmapped keys "
        "stay in the subtree's own blackboard.",
    ),
    Case(
        "subtree_autoremap",
        tree(
            '<Sequence><Script code="x:=1"/><SubTree ID="Inc" _autoremap="true"/>'
            "</Sequence>",
            {"Inc": '<Script code="x += 1; y := x * 10; _p := 5"/>'},
        ),
        2,
        pins="_autoremap shares every non-private key with the parent (x, y); keys "
        "starting with '_' stay private to the subtree.",
    ),
    Case(
        "subtree_nested_remap_and_autoremap",
        tree(
            '<Sequence><Script code="x:=2"/>'
            '<SubTree ID="Outer" a_in="{x}" a_out="{res}"/></Sequence>',
            {
                "Outer": '<SubTree ID="Inner" _autoremap="true"/>',
                "Inner": '<Script code="a_out := a_in + 100"/>',
            },
        ),
        1,
        pins="An autoremapped subtree inside a remapped one reaches the root entries "
        "through both levels.",
    ),
    Case(
        "subtree_running_halted",
        tree(
            f"<ReactiveFallback>{C('c', 'FFSF')}<SubTree ID='Work'/></ReactiveFallback>",
            {"Work": f"<Sequence>{A('a', 'S')}{A('b', 'R')}</Sequence>"},
        ),
        4,
        pins="Halting a SubTree halts the running action inside it; the subtree "
        "restarts from its first child afterwards.",
    ),
    Case(
        "subtree_pre_post_conditions",
        tree(
            '<Sequence><RunOnce><Script code="skip:=0; done:=0"/></RunOnce>'
            '<SubTree ID="Work" _skipIf="skip == 1" _onSuccess="done += 1"/>'
            '<Script code="skip := 1 - skip"/></Sequence>',
            {"Work": f"<Sequence>{A('a', 'RS')}</Sequence>"},
        ),
        4,
        pins="Pre/post conditions on a SubTree node run in the parent's blackboard: "
        "_onSuccess counts completions, _skipIf skips the whole subtree.",
    ),
    Case(
        "single_tree_without_main_attribute",
        tree(f"<Sequence>{A('a', 'RS')}</Sequence>", main="OnlyTree"),
        2,
        pins="With a single <BehaviorTree> and no main_tree_to_execute, that tree "
        "is executed whatever its ID.",
    ),
    # --------------------------------------------- restarts, past completion
    Case(
        "leaf_root_ticked_past_completion",
        tree(A("a", "RSRF")),
        5,
        pins="A leaf root is reset after completing, so the next tick calls onStart "
        "again.",
    ),
    Case(
        "condition_root",
        tree(C("a", "SFS")),
        3,
        pins="A condition root is ticked once per tick_once.",
    ),
    Case(
        "counter_across_restarts",
        tree(
            '<Sequence><RunOnce><Script code="n:=0"/></RunOnce>'
            f'<Script code="n += 1"/>{A("a", "RS")}</Sequence>'
        ),
        5,
        pins="Blackboard values persist across tree restarts while RunOnce skips "
        "the initialisation after the first run.",
    ),
    # ------------------------------------------------------------- nesting
    Case(
        "nested_patrol",
        tree(
            f"<ReactiveSequence>{C('battery', 'SSSFS')}<Fallback>{C('at_goal', 'FS')}"
            f"<Sequence>{A('plan', 'S')}{A('move', 'R')}</Sequence></Fallback>"
            "</ReactiveSequence>"
        ),
        5,
        pins="A reactive guard over a non-reactive Fallback: the guard is re-ticked "
        "every tick, the Fallback's first child is not re-checked while move runs, "
        "and a failing guard halts the whole Fallback branch.",
    ),
    Case(
        "nested_retry_of_sequence",
        tree(
            f'<RetryUntilSuccessful num_attempts="3"><Sequence>{A("a", "S")}'
            f"{A('b', 'RFRS')}</Sequence></RetryUntilSuccessful>"
        ),
        3,
        pins="A Sequence that fails after RUNNING is restarted by "
        "RetryUntilSuccessful within the same tick, from its first child.",
    ),
    Case(
        "nested_parallel_of_fallbacks",
        tree(
            f"<Parallel>"
            f"<Fallback>{C('a', 'F')}{A('b', 'RS')}</Fallback>"
            f"<ReactiveFallback>{C('c', 'FFS')}{A('d', 'R')}</ReactiveFallback>"
            f"</Parallel>"
        ),
        4,
        pins="Parallel ticks each unfinished child every tick: the completed "
        "Fallback is not re-ticked while the ReactiveFallback keeps re-checking c.",
    ),
    Case(
        "nested_switch_in_sequence_with_memory",
        tree(
            '<SequenceWithMemory><Script code="mode:=\'b\'"/>'
            '<Switch2 variable="{mode}" case_1="a" case_2="b">'
            f"{A('x', 'S')}{A('y', 'RS')}{A('z', 'S')}</Switch2>"
            f"{A('w', 'S')}</SequenceWithMemory>"
        ),
        3,
        pins="A Switch on a string key inside SequenceWithMemory: the Script is not "
        "re-run while the matched case y runs, and the sequence then continues.",
    ),
    # ------------------------------------------------------ stale wake-ups
    Case(
        "wakeup_from_halted_branch",
        tree(
            f'<Sequence><Parallel success_count="1"><Repeat num_cycles="2">'
            f"{C('a', 'S')}</Repeat>{C('b', 'S')}</Parallel>{A('c', 'R')}</Sequence>"
        ),
        2,
        pins="A wake-up emitted by a branch that is then halted (Repeat inside a "
        "Parallel that succeeds via b) is still pending when the tree returns "
        "RUNNING, so tickOnce re-ticks the root (c ticked twice).",
    ),
    Case(
        "wakeup_stays_pending_across_ticks",
        tree(
            f'<Parallel success_count="1"><Repeat num_cycles="2">'
            f"{A('a', 'SR')}</Repeat>{A('b', 'SR')}</Parallel>"
        ),
        3,
        pins="A wake-up emitted in a tick_once whose root completes is not "
        "consumed: the next tick_once that returns RUNNING re-ticks the root once "
        "more.",
    ),
    # ------------------------------------------------------ async variants
    Case(
        "async_sequence_yields_after_each_child",
        tree(
            f"<ReactiveSequence>{C('guard', 'S')}<AsyncSequence>{A('a', 'S')}{A('b', 'S')}"
            f"{A('c', 'RS')}</AsyncSequence></ReactiveSequence>"
        ),
        3,
        pins="AsyncSequence returns RUNNING with a wake-up after each child that "
        "succeeded at once, so tickOnce re-ticks the root: the guard above is ticked "
        "before b and before c within one tick_once (a plain Sequence would not).",
    ),
    Case(
        "async_fallback_yields_after_each_child",
        tree(
            f"<ReactiveSequence>{C('guard', 'S')}<AsyncFallback>{A('a', 'F')}{A('b', 'F')}"
            f"{A('c', 'S')}</AsyncFallback></ReactiveSequence>"
        ),
        2,
        pins="AsyncFallback returns RUNNING with a wake-up after each child that "
        "failed at once: the guard is re-ticked between the children.",
    ),
]
