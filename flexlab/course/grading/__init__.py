"""Grading submissions: each in a sandboxed kernel of its own, a batch of them, shards of a batch.

:mod:`.locks` (one grader per folder, uid ranges), :mod:`.seccomp` (the kernels' system-call filter),
:mod:`.sandbox` (bubblewrap, clean-up after a killed grader), :mod:`.relay` (what a kernel may send),
:mod:`.execution` (one sandboxed run), :mod:`.batch` (a batch, ``--resume``, shards and their merge).
"""
