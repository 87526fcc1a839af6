"""The notebook tests' kernel client reads a message zmq did not signal.

A `zmq.asyncio` poll waits on its socket's edge-triggered file
descriptor; when the socket's ``EVENTS`` are read by another handle
while the poll waits, a message that arrives does not wake it
(`tests/kernel_client.py` says what that did to notebook runs).  Here a
message is sent to a channel whose read is waiting, and its edge is
taken by such a read, as the module's docstring describes.
"""

import asyncio
import time
from queue import Empty

import pytest
import zmq
import zmq.asyncio
from jupyter_client.channels import AsyncZMQSocketChannel
from jupyter_client.session import Session

from .kernel_client import KernelClient, KernelManager, PolledChannel

#: A read's timeout, seconds: far longer than any slice.
TIMEOUT = 4.0


async def _read_unsignalled(channel_class):
    """(message type, seconds) of a read that a consumed edge hides."""
    context = zmq.asyncio.Context()
    sender, receiver = context.socket(zmq.PAIR), context.socket(zmq.PAIR)
    sender.bind('inproc://kernel-client')
    receiver.connect('inproc://kernel-client')
    session = Session()
    channel = channel_class(receiver, session)
    try:
        start = time.monotonic()
        read = asyncio.ensure_future(channel.get_msg(timeout=TIMEOUT))
        await asyncio.sleep(0.05)              # the read's poll now waits
        session.send(zmq.Socket.shadow(sender.underlying), 'execute_reply',
                     {'status': 'ok'})
        other_handle = zmq.Socket.shadow(receiver.underlying)
        while not other_handle.get(zmq.EVENTS) & zmq.POLLIN:
            time.sleep(0.001)                  # takes the edge
        message = await read
        return message['msg_type'], time.monotonic() - start
    finally:
        sender.close(linger=0)
        receiver.close(linger=0)
        context.term()


def test_a_polled_read_returns_an_unsignalled_message_before_its_timeout():
    msg_type, seconds = asyncio.run(_read_unsignalled(PolledChannel))
    assert msg_type == 'execute_reply'
    assert seconds < TIMEOUT / 2


def test_jupyter_clients_own_read_waits_out_its_timeout_there():
    """Why `PolledChannel` exists: the same read on jupyter_client's own
    channel returns the message only when its timeout ends.  If this
    fails, pyzmq or jupyter_client no longer miss the message, and
    `tests/kernel_client.py` can go."""
    msg_type, seconds = asyncio.run(_read_unsignalled(AsyncZMQSocketChannel))
    assert msg_type == 'execute_reply'
    assert seconds >= TIMEOUT


def test_a_polled_read_with_nothing_sent_ends_empty_at_its_timeout():
    async def read(timeout):
        context = zmq.asyncio.Context()
        socket = context.socket(zmq.PAIR)
        socket.bind('inproc://kernel-client-empty')
        try:
            start = time.monotonic()
            with pytest.raises(Empty):
                await PolledChannel(socket, Session()).get_msg(timeout=timeout)
            return time.monotonic() - start
        finally:
            socket.close(linger=0)
            context.term()

    assert asyncio.run(read(0)) < TIMEOUT
    assert asyncio.run(read(0.35)) >= 0.35


def test_the_kernel_manager_makes_clients_that_read_polled():
    manager = KernelManager(kernel_name='python3')
    client = manager.client()
    assert isinstance(client, KernelClient)
    assert all(issubclass(cls, PolledChannel) for cls in (
        client.shell_channel_class, client.iopub_channel_class,
        client.stdin_channel_class, client.control_channel_class))
