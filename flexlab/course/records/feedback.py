"""The student's feedback page: the verdicts, the notes, and the written answers under their questions.

Written by ``flexlab grade`` for every submission, and again by ``flexlab gradebook`` with the written
points. Everything that comes from a submission (names, messages, answers) is escaped.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..text import printable

__all__ = ["feedback_page", "render_markdown"]


def _markdown_renderer():
    """Markdown to HTML with every tag of the student's escaped, no image or script link loaded, math as source."""
    import mistune

    class Renderer(mistune.HTMLRenderer):
        def image(self, text, url, title=None):  # no request leaves the page (a tracking pixel, a large file)
            return f"<span class='image'>[image: {html.escape(text or url)}]</span>"

    return mistune.create_markdown(renderer=Renderer(escape=True), plugins=["math", "table", "strikethrough"])


_RENDER = []


def render_markdown(text):
    r"""A written answer (Markdown, perhaps with LaTeX) as safe HTML.

    Raw HTML in the answer is shown as text, links to ``javascript:`` are disarmed, images are shown
    as their description, and math stays as its source (``\(x^2\)``), which reads well without
    a typesetting library.

    Examples
    --------
    >>> print(render_markdown("**slow** <script>x</script> $a^2$"), end="")
    <p><strong>slow</strong> &lt;script&gt;x&lt;/script&gt; <span class="math">\(a^2\)</span></p>
    """
    try:
        if not _RENDER:
            _RENDER.append(_markdown_renderer())
        return _RENDER[0](text)
    except ImportError:  # mistune comes with nbconvert; without it, the text as it is
        return f"<div class='text'>{html.escape(text)}</div>"
    except Exception:  # any Markdown a student writes: shown as it is, and said so
        return (f"<p><i>(shown as plain text: its Markdown could not be rendered)</i></p>"
                f"<div class='text'>{html.escape(text)}</div>")


def _markdown_text(text):
    from ..authoring.written import excerpt

    return f"<div class='answer'>{render_markdown(excerpt(printable(text)))}</div>"


def _lateness(grade):
    """When it came, and what lateness cost (empty when no deadline or times were given)."""
    if not grade.submitted:
        return ""
    if grade.submitted == "not in the times manifest":
        return "<p>The times manifest does not name this submission: it is not counted late until resolved.</p>"
    if grade.late_days:
        late = (f"{grade.late_days} day{'s' if grade.late_days != 1 else ''} late: {100 * grade.penalty:g} % of its "
                "points are taken (automatic and written)")
    else:
        late = "on time"
    return f"<p>Handed in {html.escape(grade.submitted)}, {late}.</p>"


def feedback_page(grade, written_points=None):
    """The student's feedback page: the verdicts, the notes, the written answers with their questions.

    Parameters
    ----------
    grade : Grade
    written_points : dict, optional
        Question id -> (points, available, comment), from the gradebook.
    """
    written_points = written_points or {}
    title = f"Task {grade.task if grade.task is not None else '?'}: {printable(Path(grade.file).name)}"
    who = f"{html.escape(printable(grade.student))}: " if grade.student else ""
    rows = "".join(
        f"<tr><td>{html.escape(r['name'])}</td><td>{'right' if r['correct'] else ('partly' if r['score'] else 'wrong')}"
        f"</td><td>{r['score']:g} / {r['points']:g}</td><td>{html.escape(r['message'])}"
        + "".join(f"<br><i>note: {html.escape(n)}</i>" for n in r.get("notes", [])) + "</td></tr>"
        for r in grade.results)
    table = (f"<table border='1' cellpadding='4'><tr><th>answer</th><th>verdict</th><th>points</th><th>feedback</th>"
             f"</tr>{rows}</table>" if rows else "<p>(no automatically graded answers)</p>")
    written, unpaired = [], 0
    for answer in grade.written:
        if answer.get("question") is None:
            unpaired += 1
            written.append(f"<h3>Unpaired answer {unpaired}</h3><p><i>This cell could be paired with no question: its "
                           "metadata is missing and it does not follow a question's cell as released. Your instructor "
                           "reads it and marks it under the question it answers.</i></p>"
                           f"<h4>Answer</h4>{_markdown_text(answer['text'])}")
            continue
        points = answer.get("points")
        header = f"Question {html.escape(str(answer['question']))}" + (f" ({points:g} points)" if points is not None
                                                                         else "")
        if answer.get("paired") == "place":
            header += " <small>(found after the question's cell: the answer cell's metadata was missing)</small>"
        marked = written_points.get(answer.get("question"))
        verdict = ""
        if marked is not None:
            given, available, comment = marked
            verdict = (f"<p class='mark'><b>{given:g} of {available:g} points</b>"
                       + (f": {html.escape(comment)}" if comment else "") + "</p>")
        body = _markdown_text(answer["text"]) if answer.get("answered") else "<p><i>(not answered)</i></p>"
        prompt = _markdown_text(answer.get("prompt", "")) if answer.get("prompt") else ""
        written.append(f"<h3>{header}</h3>{prompt}<h4>Answer</h4>{body}{verdict}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            "<style>body{font-family:sans-serif;max-width:60em;margin:auto} .text{white-space:pre-wrap;"
            "border-left:3px solid #ccc;padding-left:0.8em} .answer{border-left:3px solid #ccc;padding-left:0.8em} "
            ".math{font-family:monospace;color:#333} td{vertical-align:top}</style></head><body>"
            f"<h1>{who}{html.escape(title)}</h1>"
            f"<p><b>{grade.score:g} of {grade.max_score:g}</b> points from the automatic checks; status "
            f"<b>{html.escape(grade.status)}</b> ({html.escape(printable(grade.reason))})</p>"
            + ("" if grade.counted else "<p><b>This notebook is not counted</b>: another one of the task is.</p>")
            + _lateness(grade)
            + 
            f"{table}<h2>Written answers</h2>{''.join(written) or '<p>(none)</p>'}</body></html>")
