"""Tests of flexlab.course.records.feedback: the student's page says every verdict, escapes every word it was sent."""

from flexlab.course.records.feedback import feedback_page, render_markdown
from flexlab.course.records.grades import Grade

RESULT = {"name": "G", "correct": False, "score": 0.0, "points": 2.0, "notes": ["<b>a note</b>"],
          "message": "G <script>alert(1)</script> has the opposite sign."}


def page(**changes):
    grade = Grade(**{"student": "<img src=x onerror=alert(1)>", "file": "/subs/ann/01_transfer_functions.ipynb",
                     "task": 1, "score": 2.0, "max_score": 8.0, "status": "ok", "reason": "not right: G",
                     "results": [RESULT], **changes})
    return feedback_page(grade, {"1.2": (2.0, 3.0, "close <i>but</i>")})


def test_every_word_a_submission_controls_is_escaped():
    shown = page(written=[{"question": "1.2", "points": 3.0, "answered": True, "text": "**why** <script>x</script>",
                           "prompt": "Why?"}])
    assert "<script>" not in shown and "<img src=x" not in shown and "<b>a note</b>" not in shown
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in shown and "&lt;b&gt;a note&lt;/b&gt;" in shown
    assert "<strong>why</strong>" in shown  # the answer's Markdown, rendered safely


def test_the_page_says_points_status_marks_and_what_was_not_counted():
    shown = page(written=[{"question": "1.2", "points": 3.0, "answered": True, "text": "slow"},
                          {"question": "1.3", "points": 2.0, "answered": False, "text": ""},
                          {"question": None, "text": "an orphan answer"}], counted=False,
                 submitted="2026-12-01T10:00:00+01:00 (LMS)", late_days=2, penalty=0.2)
    assert "<b>2 of 8</b> points from the automatic checks" in shown and "0 / 2" in shown and "wrong" in shown
    assert "<b>2 of 3 points</b>: close &lt;i&gt;but&lt;/i&gt;" in shown  # the written mark and its comment
    assert "Question 1.3 (2 points)" in shown and "(not answered)" in shown
    assert "Unpaired answer 1" in shown and "an orphan answer" in shown
    assert "This notebook is not counted" in shown
    assert "2 days late: 20 % of its points are taken" in shown


def test_markdown_that_cannot_be_rendered_is_shown_as_text_and_said_so(monkeypatch):
    from flexlab.course.records import feedback

    def broken(text):
        raise RecursionError("too deep")

    monkeypatch.setattr(feedback, "_RENDER", [broken])
    shown = render_markdown("> " * 5000 + "<b>deep</b>")
    assert "shown as plain text" in shown and "&lt;b&gt;deep&lt;/b&gt;" in shown
