"""The verdicts: what an answer is, how it is judged, and the students' self-check.

In the order they build on each other:

* :mod:`.policy`: every tolerance and bound, and the pack's precision (three significant figures);
* :mod:`.encoding` (the JSON forms' common parts), :mod:`.verdict` (a verdict and the context it is reached in,
  with its time budget), :mod:`.references` (what answers are compared with, from the model),
  :mod:`.delegation` (the formula question's guard);
* one module per kind of answer, each with its form and its judge: :mod:`.transfer_functions`, :mod:`.roots`,
  :mod:`.scalars`, :mod:`.designs`, :mod:`.recordings`, :mod:`.sweeps`, :mod:`.fits`;
* :mod:`.kinds`: the registry of kinds, :func:`.kinds.encode` and :func:`.kinds.judge`;
* :mod:`.answers`: what each task's answers are, the self-check (:func:`flexlab.check`) and the grader's
  evaluation, on the same path, so the two always agree; :mod:`.capture`: the grader's hook in the kernel.
"""
