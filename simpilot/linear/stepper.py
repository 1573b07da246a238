"""A discrete linear system stepped for a batch of replicas, its outputs computed with its state.

    x[k+1] = Phi x[k] + G v[k],   y[k] = y0 + C x[k] + D v[k].

Stored signal-major (one contiguous row per state, input and output, replicas along the row), so one
product per tick gives the next state and its outputs together, written straight into the next
tick's buffer: [x[k+1]; C x[k+1]] = [[G, Phi], [C G, C Phi]] [v[k]; x[k]]. `state` and `outputs`
are (n_replicas, n) views of it.
"""

from __future__ import annotations

import numpy as np


class LinearStepper:
    def __init__(self, Phi: np.ndarray, G: np.ndarray, C: np.ndarray, D: np.ndarray, y0: np.ndarray):
        self.n_states, self.n_inputs, self.n_outputs = Phi.shape[0], G.shape[1], C.shape[0]
        self._step = np.vstack([np.hstack([G, Phi]), np.hstack([C @ G, C @ Phi])])
        self._C_T = np.ascontiguousarray(C.T)
        self._through = np.flatnonzero(np.any(D != 0, axis=1))  # the outputs with feedthrough
        if self._through.size and np.all(np.diff(self._through) == 1):  # consecutive rows: a view, not an index
            self._through = slice(int(self._through[0]), int(self._through[-1]) + 1)
        self._D = np.ascontiguousarray(D[self._through])
        self._y0 = np.asarray(y0, float)[:, None]
        self._offset = bool(np.any(self._y0))
        self._plain = not (self._D.shape[0] or self._offset)
        self._buffers = (np.zeros((self.n_inputs + self.n_states + self.n_outputs, 0)),) * 2

    def reset(self, x0: np.ndarray) -> None:
        rows = self.n_inputs + self.n_states + self.n_outputs
        self._buffers = (np.zeros((rows, x0.shape[0])), np.zeros((rows, x0.shape[0])))
        self._views = tuple(b[self.n_inputs + self.n_states:].T for b in self._buffers)  # the outputs
        self._outputs = np.zeros((self.n_outputs, x0.shape[0]))  # with feedthrough or an operating point
        self._through_out = np.zeros((self._D.shape[0], x0.shape[0]))  # D v
        z = self._buffers[0]
        z[self.n_inputs:self.n_inputs + self.n_states] = x0.T
        z[self.n_inputs + self.n_states:] = (x0 @ self._C_T).T

    @property
    def state(self) -> np.ndarray:
        """x[k], (n_replicas, n_states) (a view, valid until the next `advance`)."""
        return self._buffers[0][self.n_inputs:self.n_inputs + self.n_states].T

    def outputs(self, v: np.ndarray) -> np.ndarray:
        """y[k] with input v at tick k, valid until the next call or `advance`."""
        if self._plain:
            return self._views[0]
        y = self._outputs
        np.copyto(y, self._buffers[0][self.n_inputs + self.n_states:])
        if self._D.shape[0]:
            y[self._through] += np.dot(self._D, v.T, out=self._through_out)
        if self._offset:
            y += self._y0
        return y.T

    def advance(self, v: np.ndarray) -> None:
        z, nxt = self._buffers
        if self.n_inputs:
            z[:self.n_inputs] = v.T
        np.dot(self._step, z[:self.n_inputs + self.n_states], out=nxt[self.n_inputs:])
        self._buffers = (nxt, z)
        self._views = self._views[::-1]

    def outputs_over(self, inputs: np.ndarray) -> np.ndarray:
        """y[k] of every tick of a span, advancing over it with its inputs v[k], (n_ticks, n_replicas, n_inputs) ->
        (n_ticks, n_replicas, n_outputs): `outputs` then `advance` tick by tick, the same products, without their
        calls where there is no feedthrough and no operating point."""
        if not self._plain:
            out = np.empty((len(inputs), inputs.shape[1], self.n_outputs))
            for y, v in zip(out, inputs):
                y[...] = self.outputs(v)
                self.advance(v)
            return out
        n_in, read, step = self.n_inputs, self.n_inputs + self.n_states, self._step
        z, nxt = self._buffers
        out = np.empty((len(inputs), self.n_outputs, z.shape[1]))  # signal-major, as the buffers
        for y, v in zip(out, inputs):
            y[...] = z[read:]
            z[:n_in] = v.T
            np.dot(step, z[:read], out=nxt[n_in:])
            z, nxt = nxt, z
        if len(inputs) % 2:
            self._buffers, self._views = (z, nxt), self._views[::-1]
        return out.transpose(0, 2, 1)
