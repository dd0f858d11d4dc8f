"""What grading leaves and what goes back to the LMS.

:mod:`.grades` (grades.csv and its journal), :mod:`.feedback` (one page per submission), :mod:`.roster` (the class,
times, the late policy), :mod:`.lms` (one module per LMS, in one registry: downloads, class exports, import files),
:mod:`.gradebook` (the marking sheet and its journal, gradebook.csv, the class report).
"""
