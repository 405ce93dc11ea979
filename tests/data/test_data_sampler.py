"""ShuffledStreamSampler: the resumable training order, and the crops seeded by its draws."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
import torch
from data_test_utils import make_cfg

from pact.data.datamodule import EpisodeDataModule
from pact.data.sampler import ShuffledStreamSampler
from pact.experiment.collection import collect

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_data_sampler")

torch.set_num_threads(1)


def take(sampler: ShuffledStreamSampler, count: int) -> list[tuple[int, int]]:
    return list(itertools.islice(iter(sampler), count))


def test_every_pass_is_a_permutation_and_passes_differ() -> None:
    items = take(ShuffledStreamSampler(10, seed=3, batch_size=4), 30)
    assert [draw for _, draw in items] == list(range(30))
    passes = [[index for index, _ in items[p * 10:(p + 1) * 10]] for p in range(3)]
    for order in passes:
        assert sorted(order) == list(range(10))
    assert passes[0] != passes[1] != passes[2]
    assert passes[0] != list(range(10))  # shuffled, not the identity


def test_a_resumed_stream_continues_the_uninterrupted_one() -> None:
    whole = take(ShuffledStreamSampler(13, seed=0, batch_size=4), 60)
    resumed = take(ShuffledStreamSampler(13, seed=0, batch_size=4, start_step=7), 32)
    assert resumed == whole[28:60]


def test_the_seed_decides_the_order() -> None:
    a = take(ShuffledStreamSampler(50, seed=0, batch_size=5), 50)
    b = take(ShuffledStreamSampler(50, seed=1, batch_size=5), 50)
    assert a == take(ShuffledStreamSampler(50, seed=0, batch_size=5), 50) and a != b


def test_processes_split_every_global_batch_without_overlap() -> None:
    batch, world, steps = 3, 4, 5
    per_rank = [take(ShuffledStreamSampler(17, 0, batch, start_step=2, rank=r, world_size=world),
                     batch * steps) for r in range(world)]
    single = take(ShuffledStreamSampler(17, 0, batch * world, start_step=2), batch * world * steps)
    for step in range(steps):
        block = slice(step * batch, (step + 1) * batch)
        merged = [item for r in range(world) for item in per_rank[r][block]]
        assert merged == single[step * batch * world:(step + 1) * batch * world]


@pytest.mark.parametrize("kwargs", [{"num_samples": 0}, {"batch_size": 0}, {"start_step": -1},
                                    {"rank": 2, "world_size": 2}, {"world_size": 0}])
def test_bad_arguments_are_refused(kwargs) -> None:
    args = {"num_samples": 5, "seed": 0, "batch_size": 2, **kwargs}
    with pytest.raises(ValueError):
        ShuffledStreamSampler(**args)


@pytest.fixture(scope="module")
def datamodule(tmp_path_factory) -> EpisodeDataModule:
    root: Path = tmp_path_factory.mktemp("sampler")
    collect(make_cfg(root))
    cfg = make_cfg(root, data={"cache_in_ram": True})
    cfg.model = {"image_size": 16, "chunk_size": 10}
    cfg.trainer = {"batch_size": 4, "num_workers": 0}
    cfg.seed = 5
    module = EpisodeDataModule(cfg)
    module.setup("fit")
    return module


def test_a_draw_decides_its_crop(datamodule: EpisodeDataModule) -> None:
    dataset = datamodule.train_set
    assert dataset.augment.enabled
    torch.manual_seed(0)
    first = dataset[(3, 100)]["image"]
    torch.manual_seed(1)  # the global generator plays no part
    assert torch.equal(dataset[(3, 100)]["image"], first)
    assert not torch.equal(dataset[(3, 101)]["image"], first)


def test_the_train_loader_is_the_stream_from_the_start(datamodule: EpisodeDataModule) -> None:
    loader = datamodule.train_dataloader()
    assert isinstance(loader.sampler, ShuffledStreamSampler) and loader.sampler.start_step == 0
    assert loader.sampler.seed == 5
    batches = list(itertools.islice(iter(loader), 3))
    again = list(itertools.islice(iter(datamodule.train_dataloader()), 3))
    for a, b in zip(batches, again, strict=True):
        assert all(torch.equal(a[key], b[key]) for key in a)
