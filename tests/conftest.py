"""Test configuration: every kernel the tests start talks over Unix-domain sockets.

Kernels started side by side over TCP (nbval and papermill in parallel pytest-xdist workers) race for
free ports: jupyter_client picks a port by binding and releasing it, and another process can take it
before the kernel binds it, which leaves a dead kernel and a 60 s wait. nbval builds its kernels with
``jupyter_client.KernelManager``; here its module gets the ipc variant of the pack (papermill runs in
the tests pass ``kernel_manager_class`` themselves, as ``flexlab run`` does).
"""

import jupyter_client.manager
import matplotlib
import nbval.kernel

from flexlab.course.authoring.notebooks import ipc_kernel_manager

nbval.kernel.KernelManager = ipc_kernel_manager(jupyter_client.manager.KernelManager)
matplotlib.use("Agg")  # the tests' own figures are drawn off screen (the notebooks' kernels choose their own)
