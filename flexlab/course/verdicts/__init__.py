"""The verdicts: what an answer is, how it is judged, and the students' self-check.

:mod:`.encoding` makes an answer's JSON form where it lives (the notebook's kernel), :mod:`.checks` judges that
form (the tolerance policy and one judge per kind of answer), :mod:`.answers` says what each task's answers are and
runs the self-check and the grader's capture hook on the same path, so the two always agree.
"""
