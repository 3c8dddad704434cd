"""Tests of mascot.verify.lemma4: L(L~) = (L + H) kron I_m and the identity (20).

References, independent of the code under test: the Laplacian printed in Section IV of
Jin et al. (2023); the characteristic polynomial of L + H for that graph derived by hand;
the Faddeev-LeVerrier recurrence (traces of matrix products, no eigensolver); numpy's
eigvalsh/inv of the full Nm x Nm matrix; connected components by a union-find written here.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from mascot.kernel.errors import DesignError
from mascot.design.graph_structure import validate_graph
from mascot.verify.lemma4 import _identity_residual, check_lemma4, laplacian

# Section IV, Jin et al. (2023): followers 1-4, agent 1 pinned to the leader.
PAPER_A = [[0, 1, 1, 0], [1, 0, 0, 0], [1, 0, 0, 1], [0, 0, 1, 0]]
PAPER_H = [1, 0, 0, 0]
PAPER_L = [[2, -1, -1, 0], [-1, 1, 0, 0], [-1, 0, 2, -1], [0, 0, -1, 1]]  # printed in Section IV


def _faddeev_leverrier(M: np.ndarray) -> np.ndarray:
    """Coefficients of det(sI - M), highest first, by the Faddeev-LeVerrier recurrence."""
    n = M.shape[0]
    coeffs, Mk = [1.0], np.zeros_like(M)
    for k in range(1, n + 1):
        Mk = M @ Mk + coeffs[-1] * np.eye(n)
        coeffs.append(-np.trace(M @ Mk) / k)
    return np.array(coeffs)


def _components(A: np.ndarray) -> list[list[int]]:
    """Connected components by union-find (independent of scipy.sparse.csgraph)."""
    parent = list(range(len(A)))

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(len(A)):
        for j in range(len(A)):
            if A[i][j] > 0:
                parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(len(A)):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def test_section_iv_laplacian_is_the_printed_one() -> None:
    np.testing.assert_array_equal(laplacian(PAPER_A), PAPER_L)
    np.testing.assert_array_equal(check_lemma4(PAPER_A, PAPER_H, 3).laplacian, PAPER_L)


def test_section_iv_eigenvalues_and_lambda_max_delta() -> None:
    # Hand derivation: ordering the agents 2-1-3-4 along the path makes L + H tridiagonal
    # with diagonal (1, 3, 2, 1) and off-diagonal -1; the continuant recurrence gives
    # p1 = s - 1, p2 = (s - 3) p1 - 1, p3 = (s - 2) p2 - p1, p4 = (s - 1) p3 - p2, so
    # det(sI - (L + H)) = s^4 - 7 s^3 + 14 s^2 - 8 s + 1.
    char_poly = [1.0, -7.0, 14.0, -8.0, 1.0]
    L_tilde = np.array(PAPER_L, float) + np.diag(PAPER_H)
    np.testing.assert_allclose(_faddeev_leverrier(L_tilde), char_poly, atol=1e-12)
    reference = np.sort(np.roots(char_poly).real)  # 0.172909, 0.661739, 2.209057, 3.956295
    res = check_lemma4(PAPER_A, PAPER_H, 3)
    np.testing.assert_allclose(res.eigenvalues, np.repeat(reference, 3), rtol=1e-10)
    assert res.positive_definite and res.identity_verified and res.components == 1
    # lambda_max(Delta) = 1 / lambda_min(L + H) = 5.783386... . The paper claims 4.4142,
    # which it does not reproduce: 4.4142 = 3 + sqrt(2) = lambda_max(L) + lambda_max(H)
    # = (2 + sqrt(2)) + 1, Weyl's upper bound on lambda_max(L + H) (true value 3.956295),
    # not lambda_max(Delta). The claim is not asserted; the independent value is.
    assert res.lambda_max_delta == pytest.approx(1.0 / reference[0], rel=1e-10)
    assert res.lambda_max_delta == pytest.approx(5.78338611675, rel=1e-9)
    assert res.lambda_max == pytest.approx(reference[-1], rel=1e-10)


def test_eigenvalues_cross_checked_on_full_augmented_matrix() -> None:
    res = check_lemma4(PAPER_A, PAPER_H, 3)
    full = np.kron(np.array(PAPER_L, float) + np.diag(PAPER_H), np.eye(3))
    np.testing.assert_array_equal(res.augmented, full)
    np.testing.assert_allclose(res.eigenvalues, np.linalg.eigvalsh(full), atol=1e-12)
    assert res.lambda_max_delta == pytest.approx(np.linalg.eigvalsh(np.linalg.inv(full)).max(), rel=1e-10)


def test_identity_check_detects_a_wrong_delta() -> None:
    # The identity check must be able to fail: with 1.01 * Delta, (28) is off by 1 %.
    A, h, m = np.array(PAPER_A, float), np.array(PAPER_H, float), 2
    aug = np.kron(np.array(PAPER_L, float) + np.diag(h), np.eye(m))
    assert _identity_residual(A, h, m, aug, np.linalg.inv(aug)) < 1e-12
    assert _identity_residual(A, h, m, aug, 1.01 * np.linalg.inv(aug)) > 1e-3
    assert _identity_residual(A, h, m, 1.01 * aug, None) > 1e-3  # (29) with a wrong L(L~)


def test_unpinned_graph_is_reported_not_raised() -> None:
    res = check_lemma4(PAPER_A, [0, 0, 0, 0], 2)
    assert not res.positive_definite and not res.identity_verified
    assert res.lambda_max_delta is None and abs(res.lambda_min) < 1e-12
    assert res.identity_residual < 1e-12  # (29) holds without positive definiteness


def test_result_is_immutable() -> None:
    res = check_lemma4(PAPER_A, PAPER_H, 1)
    assert not res.augmented.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.lambda_min = 0.0  # type: ignore[misc]


@st.composite
def _graphs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int]:
    n, m = draw(st.integers(2, 8)), draw(st.integers(1, 3))
    weight = st.sampled_from([0.0, 0.0, 0.0, 0.5, 1.0, 2.0])
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            A[i, j] = A[j, i] = draw(weight)
    h = np.array([draw(st.sampled_from([0.0, 0.0, 0.0, 0.25, 1.0, 3.0])) for _ in range(n)])
    return A, h, m


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(_graphs())
def test_positive_definite_iff_every_component_is_pinned(graph: tuple[np.ndarray, np.ndarray, int]) -> None:
    A, h, m = graph
    comps = _components(A)
    pinned = all(any(h[i] > 0 for i in c) for c in comps)  # independent criterion
    event("every component pinned" if pinned else "an unpinned component")
    if pinned:
        validate_graph(A, h)
    else:
        with pytest.raises(DesignError, match="no link to the leader") as info:
            validate_graph(A, h)
        assert info.value.key == "graph.pinning"
    res = check_lemma4(A, h, m)
    full = np.kron(np.diag(A.sum(axis=1)) - A + np.diag(h), np.eye(m))
    np.testing.assert_allclose(res.eigenvalues, np.linalg.eigvalsh(full), atol=1e-10)
    assert np.all(np.diff(res.eigenvalues) >= 0)
    assert res.positive_definite == pinned
    assert res.components == len(comps)
    if pinned:
        assert res.lambda_min > 0 and res.identity_verified and res.identity_residual <= 1e-9
        assert res.lambda_max_delta == pytest.approx(np.linalg.eigvalsh(np.linalg.inv(full)).max(), rel=1e-8)
    else:
        assert res.lambda_max_delta is None and not res.identity_verified
        assert abs(res.lambda_min) < 1e-9


@pytest.mark.parametrize(
    ("A", "h", "key", "fragment"),
    [
        ([[0, 1, 0], [1, 0, 0]], [1, 0], "graph.adjacency", "square N x N matrix; found shape (2, 3)"),
        ([[0, 1, 0], [1, 0, 1], [0, 1, 0]], [1, 0], "graph.adjacency", "N = 2 (the number of pinning gains); found 3 x 3"),
        ([[0, np.nan], [np.nan, 0]], [1, 0], "graph.adjacency", "finite entries"),
        ([[0, 1], [1]], [1, 0], "graph.adjacency", "matrix of numbers"),
        ([[0, 1, 0], [0, 0, 1], [0, 1, 0]], [1, 0, 0], "graph.adjacency", "a_12 = 1 but a_21 = 0"),
        ([[0, -1], [-1, 0]], [1, 0], "graph.adjacency", "non-negative edge weights; found a_12 = -1"),
        ([[0, 1], [1, 1]], [1, 0], "graph.adjacency", "a_22 = 1 (self-loop at agent 2)"),
        ([[0, 1], [1, 0]], [1, -1], "graph.pinning", "h_i >= 0; found h_2 = -1"),
        ([[0, 1], [1, 0]], [np.inf, 0], "graph.pinning", "found h_1 = inf"),
        ([[0, 1], [1, 0]], [[1, 0]], "graph.pinning", "vector of N pinning gains"),
        ([[0]], [1], "graph.adjacency", "at least 2 agents; found 1"),
        (
            [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]],
            [1, 0, 0, 0],
            "graph.pinning",
            "agents 3, 4 form a component with no link to the leader (every h_i = 0)",
        ),
        ([[0, 1, 0], [1, 0, 0], [0, 0, 0]], [0, 2, 0], "graph.pinning", "agent 3 forms a component with no link"),
    ],
)
def test_validate_graph_errors(A, h, key: str, fragment: str) -> None:
    with pytest.raises(DesignError, match=re.escape(fragment)) as info:
        validate_graph(A, h)
    assert info.value.key == key
    assert str(info.value).startswith(f"{key}: expected")


def test_section_iv_graph_is_valid() -> None:
    validate_graph(PAPER_A, PAPER_H)


@pytest.mark.parametrize("m", [0, -1, 1.5, True, "3"])
def test_bad_output_dimension(m) -> None:
    with pytest.raises(DesignError, match="positive integer"):
        check_lemma4(PAPER_A, PAPER_H, m)


def test_laplacian_rejects_non_square() -> None:
    with pytest.raises(DesignError, match="square"):
        laplacian([[0, 1, 0], [1, 0, 0]])


def test_a_tiny_pinning_beside_a_large_one_is_still_positive_definite() -> None:
    """Two unlinked agents with h = (3.75e-8, 1e5): L̃ = diag(h) is positive definite by inspection. The old relative
    test (λ_min > 10⁻¹² λ_max = 10⁻⁷) called it "not positive definite (Lemma 4 fails)"; the eigensolver's rounding
    bound 8Nε λ_max = 8·2·2⁻⁵²·10⁵ ≈ 3.6e-10 is far below 3.75e-8, so the sign is proven. With h = (1e-12, 1e12)
    the bound (≈ 3.6e-3) is above λ_min = 1e-12: not certifiable, which the check says in those words."""
    from mascot.verify.lemma4 import pd_bound

    ok = check_lemma4(np.zeros((2, 2)), [3.75e-8, 1e5], 1)
    assert ok.positive_definite and ok.lambda_min == pytest.approx(3.75e-8, rel=1e-12)
    assert pd_bound(2, 1e5) == pytest.approx(16 * 2.0 ** -52 * 1e5, rel=1e-15)
    wide = check_lemma4(np.zeros((2, 2)), [1e-12, 1e12], 1)
    assert not wide.positive_definite and wide.lambda_min > 0
