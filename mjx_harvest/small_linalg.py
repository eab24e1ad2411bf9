"""Small dense linear algebra unrolled at trace time.

Under ``vmap`` over thousands of envs, ``jnp.linalg`` and ``jax.scipy.linalg`` calls on
7 x 7 or 3 x 3 matrices become batched LAPACK / cuBLAS calls (getrf, potrf, trsm), which
on a GPU cost far more than the arithmetic. Written out entry by entry for a fixed, small
size, the same algorithms become a few dozen elementwise operations that XLA fuses with
the rest of the step. (Their gain on a GPU is still to be measured; the tests check them
against numpy.)
"""

import jax
import jax.numpy as jnp


def cholesky(a: jax.Array) -> jax.Array:
    """Lower-triangular L [n, n] with L L^T = a, for a small symmetric positive-definite a."""
    a = jnp.asarray(a)
    n = a.shape[0]
    rows = [[jnp.zeros((), a.dtype)] * n for _ in range(n)]
    for j in range(n):
        diag = a[j, j] - sum(rows[j][k] * rows[j][k] for k in range(j))
        rows[j][j] = jnp.sqrt(diag)
        for i in range(j + 1, n):
            off = a[i, j] - sum(rows[i][k] * rows[j][k] for k in range(j))
            rows[i][j] = off / rows[j][j]
    return jnp.stack([jnp.stack(r) for r in rows])


def cho_solve(lower: jax.Array, b: jax.Array) -> jax.Array:
    """x [n, k] with (L L^T) x = b [n, k], by forward then back substitution."""
    n = lower.shape[0]
    y = []
    for i in range(n):
        y.append((b[i] - sum(lower[i, k] * y[k] for k in range(i))) / lower[i, i])
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(lower[k, i] * x[k] for k in range(i + 1, n))) / lower[i, i]
    return jnp.stack(x)


def inverse_3x3(a: jax.Array) -> jax.Array:
    """Inverse of a [3, 3] matrix by its adjugate."""
    cols = (jnp.cross(a[1], a[2]), jnp.cross(a[2], a[0]), jnp.cross(a[0], a[1]))
    adjugate = jnp.stack(cols, axis=1)
    return adjugate / (a[0] @ cols[0])
