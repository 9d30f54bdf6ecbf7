"""The ``strouhal`` channel of one rig, fed by its parameters and diagnostics (no ROS import).

The live bridge (DDS messages decoded by rclpy) and ``replay --foxglove`` (bag messages decoded
by :mod:`flapping_ros.bag.cdr`) both hand over plain values: :meth:`StrouhalFeed.on_parameters`
with the rig's parameters from ``rig/parameters``, :meth:`StrouhalFeed.on_diagnostics` with a
DiagnosticArray's statuses. The model's St is computed on a worker thread whenever the
parameters change (the return map takes about a second), so no message waits for it; until it
is known the channel says ``model_state`` 'unknown'.
"""
import threading

from flapping_ros.live_view import strouhal_channel as sc
from flapping_ros.live_view.channels import resolve


class StrouhalFeed:
    """One rig's ``<namespace>/strouhal`` channel on ``server`` (a ViewServer).

    ``sim_name``: the rig node's full name (its diagnostics' hardware_id); ``log``: a
    callable taking one line (the model St found for new parameters).
    """

    def __init__(self, server, namespace, sim_name, log=None):
        self.sim_name = sim_name
        self.channel = server.json_channel(resolve(namespace, sc.TOPIC), sc.SCHEMA_NAME,
                                           sc.SCHEMA_BYTES)
        self._server, self._log = server, log
        self.model = (None, 'unknown')
        self._inputs = {}
        self._wake = threading.Condition()
        self._pending = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, name='model_strouhal', daemon=True)
        self._thread.start()

    def on_parameters(self, values):
        """The rig's parameters by name (a complete or partial set; merged with the last)."""
        merged = {**self._inputs, **values}
        if merged != self._inputs:
            self._inputs = merged
            with self._wake:
                self._pending = dict(merged)
                self._wake.notify()

    def _work(self):
        while True:
            with self._wake:
                while self._pending is None and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
                values, self._pending = self._pending, None
            model = sc.model_strouhal(values)
            if model != self.model:
                self.model = model
                if self._log is not None:
                    self._log(f"model St for {self.sim_name}'s parameters: "
                              + (f'{model[0]:.6g}' if model[0] is not None else model[1]))

    def on_diagnostics(self, stamp_ns, statuses, log_time=None):
        """One DiagnosticArray: ``statuses`` as ``(hardware_id, {key: value})`` pairs.

        Sends one message when a status of this rig is among them."""
        if not any(hardware_id == self.sim_name for hardware_id, _ in statuses):
            return
        running = sc.running_strouhal(statuses, self.sim_name)
        model, state = self.model
        self._server.log(self.channel, sc.message(stamp_ns, running, model, state), log_time)

    def wants_diagnostics(self):
        """Whether anyone is subscribed (the live bridge skips decoding otherwise)."""
        return self.channel.base.has_sinks()

    def close(self):
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(timeout=2.0)
