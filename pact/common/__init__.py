"""What every layer may use: errors a user can fix, the paper's reference numbers, the trial and
eval artefact types, the artefact layout, small file and hashing helpers, the stage loggers.

Nothing here imports another pact package, so any layer can import it.
"""
