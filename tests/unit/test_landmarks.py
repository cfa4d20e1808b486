"""Virtual beams from landmarks (docs/filters.md): generators, conventions, and the robot's own
view."""

from __future__ import annotations

import itertools

import pytest

from beamfilter.environment import Environment, Landmark
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.decomposition import decompose
from beamfilter.landmarks import (
    MODES,
    landmark_environment,
    landmark_word,
    pair_rays,
    simulate_robot,
    south_rays,
)
from beamfilter.simulate import polyline_crossings

BOX = ((0, 0), (12, 0), (12, 10), (0, 10))
FOUR = (Landmark("a", (7.4, 4.6)), Landmark("b", (6.9, 5.9)), Landmark("c", (6.6, 3.3)),
        Landmark("d", (3.2, 4.4)))


def points(bounded: bool = True, landmarks: tuple[Landmark, ...] = FOUR) -> Environment:
    return Environment(boundary=BOX if bounded else None, landmarks=landmarks)


def test_pair_rays_labels_and_counts() -> None:
    pairs = pair_rays(points(), "pairs")
    assert len(pairs.beams) == 12 and not any(b.directed for b in pairs.beams)
    by_label: dict[str, int] = {}
    for b in pairs.beams:
        by_label[b.label] = by_label.get(b.label, 0) + 1
    assert by_label == {"".join(p): 2 for p in itertools.combinations("abcd", 2)}
    fb = pair_rays(points(), "front-behind")
    assert len({b.label for b in fb.beams}) == 12 and not any(b.directed for b in fb.beams)
    lr = pair_rays(points(), "left-right")
    assert {b.label for b in lr.beams} == {b.label for b in fb.beams}
    assert all(b.directed for b in lr.beams)
    # the ray labelled "ji" starts at j and points away from i
    for b in fb.beams:
        front, behind = (lm.point for lm in (FOUR["abcd".index(b.label[0])],
                                              FOUR["abcd".index(b.label[1])]))
        assert b.p == pytest.approx(front)
        away = (front[0] - behind[0], front[1] - behind[1])
        along = (b.q[0] - b.p[0], b.q[1] - b.p[1])
        assert away[0] * along[0] + away[1] * along[1] > 0
        assert abs(away[0] * along[1] - away[1] * along[0]) < 1e-6 * (1 + abs(along[0]))


def test_multi_character_ids_are_joined_with_a_dash() -> None:
    env = pair_rays(points(landmarks=(Landmark("t1", (2, 2)), Landmark("t2", (6, 3)),
                                      Landmark("t3", (4, 7)))), "front-behind")
    assert "t2-t1" in {b.label for b in env.beams}


def test_generator_errors() -> None:
    with pytest.raises(InvalidEnvironmentError, match="collinear"):
        pair_rays(points(landmarks=(Landmark("a", (1, 1)), Landmark("b", (2, 2)),
                                    Landmark("c", (3, 3)))))
    with pytest.raises(InvalidEnvironmentError, match="same x"):
        south_rays(points(landmarks=(Landmark("a", (1, 1)), Landmark("b", (1, 5)))))
    with pytest.raises(InvalidEnvironmentError, match="no landmarks"):
        pair_rays(Environment(boundary=BOX))
    with pytest.raises(InvalidEnvironmentError, match="landmark id"):
        south_rays(points(landmarks=(Landmark("a b", (1, 1)),)))
    with pytest.raises(ValueError, match="unknown landmark mode"):
        landmark_environment(points(), "sideways")  # type: ignore[arg-type]


def test_south_rays_follow_the_imaginary_beam_convention() -> None:
    env = south_rays(points())
    d = decompose(env)
    # a westward crossing north of landmark d is positive, an eastward one negative
    west = polyline_crossings(d, [(5.0, 8.0), (1.0, 8.2)])
    east = polyline_crossings(d, [(1.0, 8.2), (5.0, 8.0)])
    assert [str(c.observation) for c in west] == ["d"]
    assert [str(c.observation) for c in east] == ["d'"]
    # south of the landmark there is no beam
    assert polyline_crossings(d, [(5.0, 2.0), (1.0, 2.2)]) == ()
    undirected = south_rays(points(), directed=False)
    assert not any(b.directed for b in undirected.beams)


def test_left_right_direction_is_the_front_landmark_passing_right_to_left() -> None:
    env = pair_rays(points(landmarks=(Landmark("i", (3, 3)), Landmark("j", (4, 3)),
                                      Landmark("k", (3.3, 6)))), "left-right")
    d = decompose(env)
    # beyond j on the line i -> j, moving south to north: seen from the robot looking back
    # west, j starts on the right of i and ends on its left
    up = polyline_crossings(d, [(5.0, 2.7), (5.05, 3.3)])
    assert [str(c.observation) for c in up] == ["ji"]
    down = polyline_crossings(d, [(5.05, 3.3), (5.0, 2.7)])
    assert [str(c.observation) for c in down] == ["ji'"]
    # the camera-side computation agrees
    events = landmark_word(d.environment, [(5.0, 2.7), (5.05, 3.3)], "left-right")
    assert [(e.front, e.behind, e.direction) for e in events] == [("j", "i", 1)]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("bounded", [True, False])
def test_robot_view_equals_the_beams_crossed(mode: str, bounded: bool) -> None:
    env = landmark_environment(points(bounded), mode)  # type: ignore[arg-type]
    d = decompose(env)
    for seed in range(4):
        run = simulate_robot(env, mode, steps=8, seed=seed)  # type: ignore[arg-type]
        beams_word = tuple(c.observation for c in polyline_crossings(d, run.path))
        assert run.word == beams_word
        assert len(run.regions) == len(run.word) + 1
        assert run.regions[0] == d.locate(*run.path[0]).id


def test_rays_are_cut_by_obstacles_and_the_robot_knows() -> None:
    from beamfilter.environment import Obstacle

    env0 = Environment(boundary=BOX, landmarks=FOUR[:3],
                       obstacles=(Obstacle("wall", ((9.5, 1), (10.5, 1), (10.5, 9), (9.5, 9))),))
    env = landmark_environment(env0, "front-behind")
    assert all(b.q[0] <= 9.5 + 1e-6 or b.p[0] > 9.5 for b in env.beams)
    d = decompose(env)
    for seed in range(3):
        run = simulate_robot(env, "front-behind", steps=8, seed=seed)
        assert run.word == tuple(c.observation for c in polyline_crossings(d, run.path))
