# Hyperparameters of train/bc.py per scenario (primitive mode only: sections `default`,
# `SCENARIO`, `SCENARIO-primitive`, in that order), read by the script
# (gatherzoo.learning.hyperparams); a flag given on the command line wins. The run records the
# values it used in run.json, and train/publish.py in the card.
default:
  heldout: 0.1
  batch_size: 1024
  learning_rate: 1.0e-3
  net: 128
tiny:                     # bc-tiny (its card's command)
  episodes: 60
  epochs: 40
