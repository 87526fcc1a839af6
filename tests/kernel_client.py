"""A kernel client for nbclient whose reads never miss a message.

nbclient waits for a kernel's replies with `zmq.asyncio` polls on the
client's sockets.  Such a poll waits on the socket's file descriptor,
which zmq signals edge-triggered: if the socket's ``EVENTS`` are read
by another handle of it while the poll waits, a message that has arrived
does not wake the poll, which returns only at its timeout
(`tests/test_kernel_client.py` shows it in a few lines, without a kernel;
which read does it in nbclient's runs is not traced here).  Measured here
with ipykernel 6.31, pyzmq 27.3 and nbclient 0.11, one core kept busy
(``python benchmarks/bench_notebook_stalls.py``): 7 of 20 runs of
tests/data/widget_notebook.ipynb took a whole cell timeout longer than
they should (a cell's reply, whose header shows the kernel sent it
within a second, read only at the timeout), and nbclient went on
without a word; 0 of 20 with the client here.  With no timeout, as
``jupyter nbconvert --execute`` runs by default, such a cell never
finishes.

`PolledChannel` polls in slices of `PolledChannel.SLICE` seconds up to the
caller's timeout: each new poll first asks the socket whether a message
is waiting, so a message is read at most one slice late, and a kernel
that does not reply still fails its cell at the timeout.  The notebook
tests run their kernels with `KernelManager` (`conftest.notebook_client`).
"""

import time
from queue import Empty

from jupyter_client.asynchronous.client import AsyncKernelClient
from jupyter_client.channels import AsyncZMQSocketChannel
from jupyter_client.manager import AsyncKernelManager
from traitlets import Type


class PolledChannel(AsyncZMQSocketChannel):
    """An async channel whose `get_msg` polls in short slices."""

    #: Seconds of one poll: the most a waiting message is read late.
    SLICE = 0.1

    async def get_msg(self, timeout=None):
        """The next message; `queue.Empty` after `timeout` seconds.

        As `AsyncZMQSocketChannel.get_msg`, but a message that arrives
        unsignalled is read at the end of the current slice, not at the
        end of `timeout` (never, with no timeout).
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            wait = self.SLICE if deadline is None else \
                min(self.SLICE, max(0.0, deadline - time.monotonic()))
            if await self.socket.poll(int(wait * 1000)):
                return await self._recv()
            if deadline is not None and time.monotonic() >= deadline:
                raise Empty


class KernelClient(AsyncKernelClient):
    """nbclient's async kernel client, reading with `PolledChannel`."""

    shell_channel_class = Type(PolledChannel)
    iopub_channel_class = Type(PolledChannel)
    stdin_channel_class = Type(PolledChannel)
    control_channel_class = Type(PolledChannel)


class KernelManager(AsyncKernelManager):
    """nbclient's kernel manager, whose clients are `KernelClient`."""

    client_factory = Type(KernelClient)
