"""The seed ranges do not overlap, and no two purposes derive the same noise seed for the seeds they use."""

from hexdrake.common import seeds


def test_the_terrain_seed_ranges_are_disjoint_and_the_evaluation_seeds_above_them():
    ranges = {
        "training": set(seeds.TRAINING),
        "selection": set(seeds.SELECTION),
        "train held-out": set(seeds.TRAIN_HELDOUT),
        "calibration": set(seeds.calibration_seeds()),
        "course fit": set(seeds.COURSE_FIT),
    }
    names = list(ranges)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not ranges[a] & ranges[b], (a, b)
    assert max(max(r) for r in ranges.values()) < seeds.EVALUATION_BASE
    assert seeds.course_evaluation_seeds(1000)[0] > seeds.EVALUATION_BASE + 1000  # the grid uses far fewer


def test_no_two_purposes_share_a_noise_seed():
    training = {seeds.training_noise_seed(s, g, e) for s in range(10) for g in range(50) for e in range(4)}
    selection = {seeds.selection_noise_seed(t, e) for t in seeds.SELECTION for e in range(8)}
    train_heldout = {seeds.train_heldout_noise_seed(t) for t in seeds.TRAIN_HELDOUT}
    evaluation = {seeds.evaluation_noise_seed(seeds.EVALUATION_BASE + k, e) for k in range(100) for e in range(8)}
    calibration = {seeds.evaluation_noise_seed(t, e) for t in seeds.calibration_seeds() for e in range(8)}
    courses = {seeds.course_noise_seed(c) for c in seeds.course_evaluation_seeds(100)}
    sets = [training, selection, train_heldout, evaluation, calibration, courses]
    assert sum(len(s) for s in sets) == len(set().union(*sets))
