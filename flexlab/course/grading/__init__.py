"""Grading submissions: each in a kernel of its own in its student's sandbox, a batch of them, shards of a batch.

:mod:`.locks` (one grader per folder, uid ranges), :mod:`.seccomp` (the kernels' system-call filter),
:mod:`.sandbox` (bubblewrap, a student's sandbox and their runs' folders, clean-up after a killed grader),
:mod:`.zygote` (in the sandbox: the pack imported once, a kernel forked per notebook), :mod:`.launcher` (the
kernel as its manager sees it), :mod:`.relay` (what a kernel may send), :mod:`.execution` (one sandboxed run),
:mod:`.batch` (a batch, ``--resume``, shards and their merge).
"""
