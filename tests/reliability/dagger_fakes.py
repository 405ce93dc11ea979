"""A fake DAgger trial (tests/fakes/fake_trials.py, ``dagger=`` this function): the real
relabelled trial (``pact.experiment.dagger.run_relabelled_trial``), whose labels count as valid on
even seeds only, so a test can watch the collector keep or re-run attempts with a random policy
(which never lets the expert read a direction)."""

from pact.experiment.dagger import run_relabelled_trial


def relabelled_trial_valid_on_even_seeds(**kwargs):
    record, meta = run_relabelled_trial(**kwargs)
    meta["labels_valid"] = meta["seed"] % 2 == 0
    return record, meta
