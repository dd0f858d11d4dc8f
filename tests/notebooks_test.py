"""The notebooks: conventions of the design (§5), clean committed outputs, and papermill runs.

nbval (configured in pyproject.toml) re-executes the committed notebooks and compares their outputs. The
papermill runs here execute every notebook with a non-default inertia and check that its saved results
changed as the physics says, against the closed-form results of tests/derivations.py.
"""

import json
import re
from pathlib import Path

import nbformat
import numpy as np
import papermill
import pytest

from flexlab import LabParams, ShaftParams
from flexlab.tasks import LAST_TASK
from flexlab.course.authoring.notebooks import ipc_kernel_manager

from derivations import antiresonance, closed_form, dc_gains, resonance

NOTEBOOKS_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOKS_DIR.glob("[0-9][0-9]_*.ipynb"))
IDS = [p.stem for p in NOTEBOOKS]
NOMINAL = ShaftParams()
DOUBLED = ShaftParams(J=2 * NOMINAL.J)

VOLATILE = {
    "a memory address": re.compile(r"0x[0-9a-fA-F]{6,}"),
    # wall-clock measurements (%time, tqdm bars, "took 1.2 s"); physical times like "Ts = 1 ms" are fine
    "a timing": re.compile(r"(Wall time|CPU times|elapsed|took \d|\d\s*(it/s|s/it)|\[\d\d:\d\d<)"),
    "a warning": re.compile(r"Warning|warn\(", re.IGNORECASE),
    "a temporary path": re.compile(r"/tmp/"),
}


def load(path):
    return nbformat.read(path, as_version=4)


def code_cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def output_text(output):
    if output.output_type == "stream":
        return output.text
    if output.output_type == "error":
        return "\n".join(output.traceback)
    return "\n".join(str(v) for k, v in output.get("data", {}).items() if k.startswith("text/"))


def test_the_notebooks_exist():
    tasks = {int(p.name[:2]) for p in NOTEBOOKS}
    assert tasks == set(range(1, LAST_TASK + 1))  # the manual's 11 tasks and the identification extension


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_opening_follows_the_conventions(path):
    nb = load(path)
    task = int(path.name[:2])
    assert nb.metadata["flexlab"]["task"] == task
    first = nb.cells[0]
    assert first.cell_type == "markdown" and first.source.startswith(f"# Task {task} — ")
    assert len(first.source.split("\n\n")) >= 2, "a purpose paragraph follows the title"
    imports, parameters = nb.cells[1], nb.cells[2]
    assert imports.cell_type == "code"
    assert all(re.match(r"(import |from |\s|\)|$)", line) for line in imports.source.splitlines())
    assert parameters.metadata.get("tags") == ["parameters"]
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    for line in parameters.source.splitlines():
        assert re.match(r"\w+: \w+ = .+  # .+", line), f"parameter not annotated and commented: {line!r}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_solutions_are_marked(path):
    nb = load(path)
    opened = 0
    for cell in code_cells(nb):
        begins = cell.source.count("### BEGIN SOLUTION")
        ends = cell.source.count("### END SOLUTION")
        assert begins == ends, f"unbalanced solution markers in {cell.source[:60]!r}"
        opened += begins
    solution_markdown = [c for c in nb.cells if "solution" in c.metadata.get("tags", [])]
    assert all(c.cell_type == "markdown" for c in solution_markdown)
    if path.name.startswith("11"):
        return  # the conclusion asks for no exercise: a checklist and the feedback form
    assert opened >= 1, "every notebook of tasks 1-10 has at least one exercise"
    headings = [c for c in nb.cells if c.cell_type == "markdown" and re.search(r"^## (Question|Exercise)", c.source, re.M)]
    assert headings


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_committed_outputs_are_clean(path):
    nb = load(path)
    counts = [c.execution_count for c in code_cells(nb)]
    assert counts == list(range(1, len(counts) + 1)), "executed top to bottom, every cell"
    for cell in code_cells(nb):
        for output in cell.outputs:
            assert output.output_type != "error", cell.source
            assert not (output.output_type == "stream" and output.name == "stderr"), output.text
            text = output_text(output)
            for what, pattern in VOLATILE.items():
                assert not pattern.search(text), f"{what} in the output of {cell.source[:60]!r}: {text[:200]!r}"
            if "application/vnd.jupyter.widget-view+json" in output.get("data", {}):
                assert "nbval-ignore-output" in cell.metadata.get("tags", []), "widget cells are not compared"
            if "image/png" in output.get("data", {}):
                assert len(output.data["image/png"]) < 200_000, "figures at modest dpi"
    assert path.stat().st_size < 400_000


def execute(path, out, **parameters):
    """papermill, with the kernel over Unix-domain sockets (as flexlab run does)."""
    papermill.execute_notebook(str(path), str(out), parameters=parameters, cwd=str(path.parent), progress_bar=False,
                               kernel_manager_class=ipc_kernel_manager())
    return load(out)


def run_with(path, tmp_path, **parameters):
    tmp_path.mkdir(parents=True, exist_ok=True)
    results_file = tmp_path / "results.json"
    executed = execute(path, tmp_path / path.name, results_file=str(results_file), **parameters)
    for cell in code_cells(executed):
        for output in cell.outputs:
            assert not (output.output_type == "stream" and output.name == "stderr"), output.text
            assert not VOLATILE["a warning"].search(output_text(output))
            # the instructor's copy run with other parameters passes its own self-checks
            assert not re.search(r"^✘", output_text(output), re.M), output_text(output)
    task = int(path.name[:2])
    return json.loads(results_file.read_text())[f"task{task:02d}"]


def complex_list(pairs):
    return np.array([complex(re, im) for re, im in pairs])


def check_task01(saved):
    # the zeros of the saved G sit at the doubled-J antiresonance; the DC gains do not depend on J
    zeros = np.roots(saved["G"]["num"])
    assert max(zeros.imag) == pytest.approx(antiresonance(DOUBLED), rel=1e-9)
    assert max(zeros.imag) == pytest.approx(antiresonance(NOMINAL) / np.sqrt(2), rel=1e-3)
    assert np.polyval(saved["G"]["num"], 0) / np.polyval(saved["G"]["den"], 0) == pytest.approx(dc_gains()[0])
    assert saved["dc_gain_Gz"] == pytest.approx(dc_gains()[1])


def check_frequencies(saved):
    assert saved["antiresonance"] == pytest.approx(antiresonance(NOMINAL) / np.sqrt(2), rel=1e-3)
    assert saved["resonance"] == pytest.approx(resonance(NOMINAL) / np.sqrt(2), rel=3e-3)


def check_task03(saved):
    check_frequencies(saved)
    assert (saved["relative_degree_G"], saved["relative_degree_Gz"]) == (2, 4)


def check_task04(saved):
    zeros_G = complex_list(saved["zeros_G"])
    assert max(zeros_G.imag) == pytest.approx(antiresonance(NOMINAL) / np.sqrt(2), rel=1e-3)
    poles_G = complex_list(saved["poles_G"])
    assert poles_G[-1] == pytest.approx(-1 / NOMINAL.T1)  # the filter pole does not move
    assert max(poles_G.imag) == pytest.approx(resonance(NOMINAL) / np.sqrt(2), rel=3e-3)
    assert saved["zeros_Gz"] == []
    np.testing.assert_allclose(complex_list(saved["poles_Gz"]), poles_G)


def check_task06(saved):
    # run with J four times the nominal: the frequencies halve, the reference stays
    assert saved["antiresonance"] == pytest.approx(antiresonance(NOMINAL) / 2, rel=1e-3)
    assert saved["resonance"] == pytest.approx(resonance(NOMINAL) / 2, rel=3e-3)
    assert saved["antiresonance_reference"] == pytest.approx(antiresonance(NOMINAL), rel=1e-9)


def check_task05(saved):
    # with twice the inertia and long holds, the speeds still settle at DC gain x level: J is not in G(0)
    gain_G, gain_Gz = dc_gains()
    levels_u = [0.0, 5.0, 10.0, 5.0, -5.0, -10.0, -5.0, 0.0]
    levels_z = [0.0, 0.3, 0.0, -0.3, 0.0]
    np.testing.assert_allclose(saved["input_step_speeds"], gain_G * np.array(levels_u), rtol=0, atol=0.01 * 227)
    np.testing.assert_allclose(saved["load_step_speeds"], gain_Gz * np.array(levels_z), rtol=0, atol=0.01 * 27)


def check_task09_replay(saved):
    # the committed recordings were made by data/make_recordings.py with the notebook's defaults
    ratios = np.array(saved["input_step_ratios"])
    assert ratios.size == 6 and np.all((0.94 < ratios) & (ratios < 1.0)), ratios  # the rig is slower
    rig, model = np.array(saved["load_step_speeds_rig"]), np.array(saved["load_step_speeds_model"])
    assert np.all(np.abs(rig) <= np.abs(model) + 1e-9)  # friction: the rig never outruns the model
    assert abs(rig[2]) < 1e-9 and abs(rig[4]) < 1e-9  # stiction: at rest once the load is gone


def check_task08(saved):
    # a coarse sweep still finds the rig's own antiresonance sqrt(f/J2) and resonance ~ sqrt(f (1/J1 + 1/J2))
    lab = LabParams()
    assert saved["antiresonance"] == pytest.approx(np.sqrt(lab.f / lab.J2), rel=0.05)
    assert saved["resonance"] == pytest.approx(np.sqrt(lab.f * (1 / lab.J1 + 1 / lab.J2)), rel=0.05)
    assert len(saved["omega"]) == 16
    assert 240 < saved["lab_time"] < 450  # 16 of the 40 frequencies: a share of the quarter hour


def check_task07(saved):
    # run with wc = 2 rad/s: the hint procedure, derived here from the closed-form G, gives the gains
    num, _, den = closed_form()
    G_2j = np.polyval(num, 2j) / np.polyval(den, 2j)
    Ki = 2.0 * np.tan(np.radians(180 + np.degrees(np.angle(G_2j)) - 60))
    Kp = 1 / abs(G_2j * (1 - 1j * Ki / 2.0))
    assert saved["Kp"] == pytest.approx(Kp, rel=1e-9) and saved["Ki"] == pytest.approx(Ki, rel=1e-9)
    assert saved["crossovers"][0] == pytest.approx(2.0, rel=1e-6)
    assert saved["phase_margins"][0] == pytest.approx(60.0, abs=1e-6)
    assert saved["passed"] and saved["peak_command"] < 15.0  # a slower design pushes less than the 3 rad/s one


def check_task10(saved):
    assert (saved["Kp"], saved["Ki"]) == (0.135, 1.8)
    # the rig follows the simulation closely: overshoot within 5 points, settling within 0.3 s
    np.testing.assert_allclose(saved["overshoot_rig"], saved["overshoot_model"], atol=5)
    np.testing.assert_allclose(saved["settling_time_rig"], saved["settling_time_model"], atol=0.3)
    assert len(saved["load_peak_errors_rig"]) == 6 and max(saved["load_peak_errors_rig"]) < 10


def check_task12(saved):
    # another seed, a shorter sweep and shorter steps: the fit still finds the rig's constants (data/lab_params.toml)
    lab = LabParams()
    for name in ("J1", "J2", "f"):
        assert saved[name] == pytest.approx(getattr(lab, name), rel=0.02), name
    for name in ("Kv1", "Kv2", "Mc", "Ms"):
        assert saved[name] == pytest.approx(getattr(lab, name), rel=0.10), name
    for name, error in saved["errors_fitted"].items():
        assert 3 * error < saved["errors_nominal"][name], name


PAPERMILL_RUNS = {
    1: ({"J": DOUBLED.J}, check_task01),
    2: ({"J": DOUBLED.J}, check_frequencies),
    3: ({"J": DOUBLED.J}, check_task03),
    4: ({"J": DOUBLED.J}, check_task04),
    5: ({"J": DOUBLED.J, "hold": 30.0}, check_task05),
    6: ({"J": 4 * NOMINAL.J, "J_reference": NOMINAL.J}, check_task06),
    7: ({"wc": 2.0}, check_task07),
    8: ({"frequencies": 16, "measure_disturbance": False}, check_task08),
    10: ({"Kp": 0.135, "Ki": 1.8}, check_task10),
    9: ({"source": str(NOTEBOOKS_DIR.parent / "data" / "recordings")}, check_task09_replay),
    12: ({"seed": 4, "frequencies": 12, "hold": 4.0, "repeats": 1}, check_task12),
}


def test_replayed_recordings_give_the_virtual_rigs_results(tmp_path):
    path = NOTEBOOKS_DIR / "09_rig_step_responses.ipynb"
    replayed = run_with(path, tmp_path / "replay", source=str(NOTEBOOKS_DIR.parent / "data" / "recordings"))
    virtual = run_with(path, tmp_path / "virtual")
    assert replayed == virtual


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if not p.name.startswith("11")],
                         ids=[i for i in IDS if not i.startswith("11")])
def test_papermill_run_with_another_inertia(path, tmp_path):
    task = int(path.name[:2])
    assert task in PAPERMILL_RUNS, f"notebook {path.name} needs a papermill check in PAPERMILL_RUNS"
    parameters, check = PAPERMILL_RUNS[task]
    check(run_with(path, tmp_path, **parameters))


def test_papermill_help_explains_the_parameters():
    params = papermill.inspect_notebook(str(NOTEBOOKS[0]))
    assert params["J"]["inferred_type_name"] == "float"
    assert "inertia" in params["J"]["help"]
    assert params["results_file"]["default"] == '"flexlab-results.json"'


def test_task_10_takes_its_gains_from_task_7(tmp_path):
    """The results file hands task 7's design to task 10."""
    results_file = tmp_path / "results.json"
    for name, parameters in (("07_pi_design.ipynb", {"wc": 2.5}), ("10_pi_verification.ipynb", {})):
        execute(NOTEBOOKS_DIR / name, tmp_path / name, results_file=str(results_file), **parameters)
    saved = json.loads(results_file.read_text())
    assert saved["task10"]["Kp"] == saved["task07"]["Kp"] and saved["task10"]["Ki"] == saved["task07"]["Ki"]
    assert saved["task07"]["crossovers"][0] == pytest.approx(2.5, rel=1e-6)


def test_conclusion_shows_the_students_own_results(tmp_path):
    """Task 11 reads the results file: the figures in it appear in the table, missing ones fall back."""
    results_file = tmp_path / "results.json"
    results_file.write_text(json.dumps({"task08": {"antiresonance": 5.04321, "resonance": 7.1987}}))
    executed = execute(NOTEBOOKS_DIR / "11_conclusion.ipynb", tmp_path / "11.ipynb", results_file=str(results_file),
                       feedback_file=str(tmp_path / "fb.json"))
    html = " ".join(o.get("data", {}).get("text/html", "") for c in code_cells(executed) for o in c.outputs)
    assert "<td>5.04</td>" in html and "<td>7.20</td>" in html  # the student's measured values
    assert "<td>4.99</td>" in html  # the model's, task 3 not having been saved


# ---------------------------------------------------------------------------- the student's copy

@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_every_written_answer_follows_its_question(path):
    nb = load(path)
    for index, cell in enumerate(nb.cells):
        if "solution" not in cell.metadata.get("tags", []):
            continue
        meta = cell.metadata.get("flexlab", {})
        assert {"question", "points", "rubric"} <= set(meta) and meta["points"] > 0 and meta["rubric"], meta
        before = next(c for c in reversed(nb.cells[:index]) if c.cell_type == "markdown")
        asks = "?" in before.source or before.source.lstrip("# ").startswith("Question")
        assert "solution" not in before.metadata.get("tags", []) and asks, (
            f"the answer to {meta['question']} is not preceded by its question: {before.source[:80]!r}")
    ids = [c.metadata["flexlab"]["question"] for c in nb.cells if "solution" in c.metadata.get("tags", [])]
    assert len(ids) == len(set(ids)), "question ids are unique"


def _forms(value):
    """The ways a notebook would print a number or a root."""
    from flexlab import format_complex

    value = complex(value)
    parts = [p for p in (value.real, value.imag) if abs(p) > 1e-9]
    texts = {format_complex(value), format_complex(value, 3), format_complex(value, decimals=4),
             format_complex(value, decimals=3), format_complex(value, decimals=2)}
    for p in parts:
        texts.update({f"{p:.4g}", f"{p:.3g}", f"{p:.4f}", f"{p:.3f}", f"{abs(p):.4g}", f"{abs(p):.3f}"})
    # numbers a text uses for other things too (the filter pole at 50, the slow pole near 0.55) say nothing
    return {t for t in texts if len(t.strip("-")) >= 4 and not re.fullmatch(r"-?(50|0\.55)(\.0*)?0*", t)}


def variables(source):
    """The names a cell's code uses (not the words in its strings)."""
    import ast

    return {node.id for node in ast.walk(ast.parse(source)) if isinstance(node, ast.Name)}


def graded_values(task):
    """Strings that would give a graded answer of ``task`` away."""
    from flexlab import J_INCREASED, design_pi, poles, state_space, transfer_functions, zeros
    from flexlab.pi import fastest_design

    G, Gz = transfer_functions()
    if task == 1:
        return {f"{c:.4g}" for tf in (G, Gz) for c in np.concatenate([tf.num[0][0], tf.den[0][0]]) if abs(c) != 1}
    if task == 4:
        return set().union(*(_forms(r) for r in np.concatenate([poles(state_space()), zeros(G)])))
    if task == 6:
        heavy, _ = transfer_functions(ShaftParams(J=J_INCREASED))
        return set().union(*(_forms(r) for r in np.concatenate([poles(heavy), zeros(heavy)])))
    if task == 7:
        designs = (design_pi(G, 3.0, 60.0), fastest_design())
        return set().union(*(_forms(d.Kp) | _forms(d.Ki) for d in designs))
    return set()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_no_graded_answer_is_shown_outside_the_solutions(path):
    """Executed with the instructor's solutions, no cell of the student's copy shows a graded value of its task,
    unless the cell works on the student's own answer variables."""
    from flexlab.course.verdicts.answers import ANSWERS

    task = int(path.name[:2])
    names = {a.name for a in ANSWERS.get(task, ())}
    secrets = graded_values(task)
    for cell in code_cells(load(path)):
        if "### BEGIN SOLUTION" in cell.source or names & variables(cell.source):
            continue
        text = "\n".join(output_text(o) for o in cell.outputs)
        shown = sorted(s for s in secrets if re.search(rf"(?<![\d.]){re.escape(s)}(?![\d])", text))
        assert not shown, f"{path.name}: {cell.source[:60]!r} shows {shown}"


# ---------------------------------------------------------------------------- flexlab run

def test_run_with_a_relative_folder_and_two_jobs(tmp_path, monkeypatch):
    """Each thread's papermill must not move the process's working directory under the others (issue 22)."""
    from flexlab.course.authoring.notebooks import run_notebooks

    monkeypatch.chdir(tmp_path)
    chosen = [NOTEBOOKS_DIR / name for name in ("01_transfer_functions.ipynb", "03_bode_analysis.ipynb",
                                                "04_poles_and_zeros.ipynb")]
    runs = run_notebooks("build/run", chosen, progress=False, jobs=2)
    assert [r.ok for r in runs] == [True] * 3, [r.reason for r in runs]
    assert Path.cwd() == tmp_path  # the process's working directory is where it was
    for path in chosen:
        executed = load(tmp_path / "build" / "run" / path.name)
        assert all(c.execution_count for c in code_cells(executed))
        assert not [o for c in code_cells(executed) for o in c.outputs if o.output_type == "error"]
        assert "<html" in (tmp_path / "build" / "run" / path.name).with_suffix(".html").read_text()[:200].lower()


def test_run_names_a_failing_notebook_with_its_cell_and_error(tmp_path, capsys):
    from flexlab.cli import main

    source = load(NOTEBOOKS_DIR / "03_bode_analysis.ipynb")
    source.cells.insert(3, nbformat.v4.new_code_cell("raise RuntimeError('a broken cell')"))
    folder = tmp_path / "nbs"
    folder.mkdir()
    nbformat.write(source, folder / "03_bode_analysis.ipynb")
    assert main(["run", "--notebooks", str(folder), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    out = capsys.readouterr()
    # the cell as JupyterLab numbers it after a Run All (papermill's injected parameters cell not counted), with
    # its first line
    number = sum(cell.cell_type == "code" for cell in source.cells[:4])
    assert (f"FAILED 03_bode_analysis.ipynb: cell [{number}] (\"raise RuntimeError('a broken cell')\"): "
            "RuntimeError: a broken cell") in out.out, out.out
    assert "Traceback" not in out.out + out.err


def imported_names(nb):
    """The names a notebook imports from flexlab."""
    import ast

    names = set()
    for cell in code_cells(nb):
        try:
            tree = ast.parse(cell.source)
        except SyntaxError:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == "flexlab":
                names |= {alias.name for alias in node.names}
    return names


def secrets_of(task):
    """What would give a graded answer of ``task`` away, in numbers or (task 3) in words."""
    return graded_values(task) | ({"(2, 4)", "relative degree 2", "relative degree 4", "relative degrees 2 and 4"}
                                  if task == 3 else set())


#: A relative half-width, "± 0.012 %": an interval's, which no task grades (notebook 12's is not task 6's pole at
#: -0.012). Only these: "-0.0249 ± 4.99j" is a pair of zeros.
PERCENT_HALF_WIDTH = re.compile(r"± [\d.eE+-]+ %")


def shown_secrets(text, secrets):
    """The secrets ``text`` shows as figures of their own, its relative half-widths left out."""
    text = PERCENT_HALF_WIDTH.sub("", text)
    return sorted(s for s in secrets if re.search(rf"(?<![\d.]){re.escape(s)}(?![\d])", text))


def test_a_percent_half_width_is_no_secret_and_a_pole_pair_is():
    assert shown_secrets("J1 0.00041 ± 0.012 %", {"0.012"}) == []
    assert shown_secrets("the zeros lie at -0.02 ± 4.99j", {"4.99"}) == ["4.99"]
    assert shown_secrets("± 0.012 rad/s", {"0.012"}) == ["0.012"]  # a half-width in units may be a figure


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_no_graded_answer_in_the_help_or_the_widgets_of_a_notebook(path):
    """help() of every name a notebook imports, and the readouts of its widgets, show no graded value of its task;
    help() shows none of a later task's either (notebook 02's names once showed 4.987 and 7.031, task 4's roots)."""
    import pydoc

    import flexlab

    task = int(path.name[:2])
    secrets = secrets_of(task)
    later = set().union(*(secrets_of(other) for other in range(task, LAST_TASK + 1)))
    nb = load(path)
    names = imported_names(nb)
    assert names, f"{path.name} imports nothing from flexlab"
    for name in sorted(names):
        text = pydoc.render_doc(getattr(flexlab, name), renderer=pydoc.plaintext)
        assert not shown_secrets(text, later), f"help({name}) in {path.name} shows {shown_secrets(text, later)}"
    J = float(re.search(r"^J: float = ([0-9.e-]+)", next(
        c.source for c in code_cells(nb) if "parameters" in c.metadata.get("tags", [])) + "\nJ: float = 402e-6",
        re.M).group(1))
    if "InertiaExplorer" in names:
        explorer = flexlab.InertiaExplorer(ShaftParams(J=J))
        labels = " ".join(t.get_text() for t in explorer.figure.texts + [
            t for ax in explorer.figure.axes for t in ax.texts])
        text = explorer.readout.value + labels
        assert not shown_secrets(text, secrets), f"the InertiaExplorer of {path.name} shows {shown_secrets(text, secrets)}"
    if "PITuner" in names:
        text = flexlab.PITuner().readout.value
        assert not shown_secrets(text, secrets), f"the default PITuner of {path.name} shows {shown_secrets(text, secrets)}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_no_notebook_shows_or_imports_what_another_task_grades(path):
    """Executed with the instructor's solutions (its committed outputs, which nbval holds to a fresh run), no
    notebook prints a graded value of another task at the precision that task's grader accepts, and none imports
    a function that answers another task's question in one call (notebook 03 and relative_degree, say)."""
    from flexlab.course.verdicts.answers import ANSWERS

    task = int(path.name[:2])
    nb = load(path)
    names = {a.name for a in ANSWERS.get(task, ())}
    # what the student's own work prints (a solution, a cell on their answers, their saved results) is theirs to see
    text = "\n".join(output_text(o) for c in code_cells(nb) if "### BEGIN SOLUTION" not in c.source
                     and not (names | {"load_results", "get_result"}) & variables(c.source) for o in c.outputs)
    for other in range(1, LAST_TASK + 1):
        if other != task:
            assert not shown_secrets(text, secrets_of(other)), (
                f"{path.name} shows task {other}'s {shown_secrets(text, secrets_of(other))}")
    from flexlab.course.authoring.release import release_notebook

    answering = {"relative_degree": 3, "fastest_design": 7}
    for name in imported_names(release_notebook(nb)):  # what the student's copy imports
        assert name not in answering, f"{path.name} imports {name}, which answers task {answering[name]} in one call"
