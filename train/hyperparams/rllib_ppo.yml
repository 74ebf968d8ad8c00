# Hyperparameters of train/rllib_ppo.py per scenario and action mode, read by the script
# (gatherzoo.learning.hyperparams): sections `default`, `SCENARIO`, `SCENARIO-MODE` in that
# order; a flag given on the command line wins. The run records the values it used in
# run.json, and train/rllib_publish.py in the card.
default:                  # rllib-ppo-macro-tiny (its card's command)
  train_batch: 1000
  minibatch: 256
  epochs: 4
  lr: 3.0e-4
  entropy: 0.01
  gamma: 0.99
  hidden: 128
small-rooms-macro:        # rllib-ppo-macro-small-rooms
  train_batch: 700
