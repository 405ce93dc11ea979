"""Episode store, manifest, split and loaders (the LightningDataModule is in ``datamodule``).

Readers for every stage (calibration and report use these too)::

    from pact.data import load_episode, read_manifest
"""

from pact.data.episode_file import DatasetError, EpisodeReader, load_episode
from pact.data.manifest import read_manifest, store_dir_of
from pact.data.split import stratified_split

__all__ = [
    "DatasetError",
    "EpisodeReader",
    "load_episode",
    "read_manifest",
    "store_dir_of",
    "stratified_split",
]
