"""The course half of flexlab: answers and their verdicts, the student edition, grading and the records.

Layers, each importing only those below it and the lab modules of :mod:`flexlab` (``tests/layout_test.py``
holds this list to the tree and to the imports):

1. :mod:`.text` (one printable text per name, quoted words, CSV cells no spreadsheet runs) and :mod:`.files`
   (reading what a submission controls: regular files only, sizes bounded);
2. :mod:`.verdicts` (an answer's JSON form, made where the answer lives; the tolerance policy and one judge per
   kind of answer; what each task's answers are, the students' :func:`check` and the kernel's capture hook);
3. :mod:`.authoring` (headless runs, the student version and workspace, the written questions, the edition);
4. :mod:`.records` (grades.csv and its journal, the feedback pages, the class and its times, the LMSs'
   downloads, exports and import files, the marking sheet and the gradebook);
5. :mod:`.grading` (locks and uid ranges, the sandbox, its zygote and system-call filter, the relay, one
   sandboxed run, the submissions and their shards, a batch on the grader's rig).

Nothing here is imported by ``import flexlab`` except, on first use, :func:`flexlab.check`.
"""

from pathlib import Path

#: The pack's source tree (the folder that holds flexlab/, notebooks/ and data/): computed here, once, so that no
#: module's own depth in the package decides where the notebooks are.
SOURCE_ROOT = Path(__file__).resolve().parents[2]
