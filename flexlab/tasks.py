"""The pack's tasks and the file that carries results between them: the one place every other file reads.

Nothing here imports anything, so the quick commands (``flexlab workspace``, ``flexlab handin``) and the
grader's file handling can know the tasks without loading the model.
"""

__all__ = ["LAST_TASK", "EXTENSION_TASKS", "RESULTS_FILE"]

#: The tasks: 1 to 11 of the manual, and 12, the identification extension.
LAST_TASK = 12
#: Tasks beyond the manual: graded like the others, their points reported apart from the course's total.
EXTENSION_TASKS = (12,)
#: The results file's name, resolved against the working directory (the notebooks' folder in Jupyter).
RESULTS_FILE = "flexlab-results.json"
