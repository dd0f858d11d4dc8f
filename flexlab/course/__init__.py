"""The course half of flexlab: answers and their checks, the student release, grading and the gradebook.

Layers, each importing only those below it and the lab modules of :mod:`flexlab`:

1. :mod:`.encoding` (the JSON form of an answer, made where the answer lives: the notebook's kernel);
2. :mod:`.checks` (the tolerance policy and one judge per kind of answer) and :mod:`.written`
   (the written questions of the source notebooks);
3. :mod:`.answers` (what each task's answers are; the students' :func:`check`);
4. :mod:`.notebooks` (headless runs), :mod:`.release` (the student version and workspace);
5. :mod:`.sandbox`, :mod:`.relay` (what a kernel may send the grader), :mod:`.execution` (one submission in a
   sandboxed kernel), :mod:`.grading` (a batch);
6. :mod:`.roster` (the class, times, late policy), :mod:`.lms` (the LMSs' downloads, class exports and import
   files);
7. :mod:`.gradebook` (written points joined with the automatic ones, the class report, the LMS import file).

Nothing here is imported by ``import flexlab`` except, on first use, :func:`flexlab.check`.
"""
