"""The instructor's sources made into what students get.

:mod:`.notebooks` (headless runs, refresh), :mod:`.release` (the student version and the workspace),
:mod:`.written` (the written questions), :mod:`.edition` (the student edition: a folder and a zip).
"""
