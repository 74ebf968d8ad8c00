# Hyperparameters of train/ppo.py per scenario and action mode, read by the script
# (gatherzoo.learning.hyperparams): the sections `default`, `SCENARIO` and `SCENARIO-MODE`
# apply in that order, and a flag given on the command line wins over all of them. The run
# records the values it used in run.json, and train/publish.py in the card.
#
# Each scenario's section holds the settings of the published policy named beside it (its
# card's command); budgets (--total-steps, --wall-budget-s), evaluation and --init stay flags.
default:                  # ppo-macro-tiny, -tiny-workers, -small-rooms-workers, -small-halls-workers
  algo: MaskablePPO
  n_copies: 16
  n_steps: 64
  batch_size: 512
  n_epochs: 4
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  net: 128
tiny-primitive:           # bc-ppo-tiny (with --init policies/bc-tiny.zip)
  batch_size: 1024
  shaping: 0.05
paper-a-macro:            # ppo-macro-paper-a (with --init policies/ppo-macro-small-halls-workers.zip)
  n_copies: 4
  batch_size: 1024
  learning_rate: 1.0e-4
paper-d-macro:            # ppo-macro-paper-d (with --init policies/ppo-macro-small-halls-workers.zip)
  n_copies: 4
  batch_size: 1024
  learning_rate: 1.0e-4
generated-macro:          # generalist (with --init policies/ppo-macro-small-halls-workers.zip)
  learning_rate: 1.0e-4
