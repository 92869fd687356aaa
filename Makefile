# washout-gym: the two commands a new user needs are `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv demo experiment recordings test test-slow soak test-interop test-rllib lint type bench clean

venv: $(STAMP)

# torch==2.13.0 first: it is the CPU build on this machine's disk; anything else pulls CUDA.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The light interop extras (TorchRL, Tianshou) go into the same venv so their tests run.
TEST_STAMP := $(VENV)/.installed-test

$(TEST_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[dev,torchrl,tianshou]'
	touch $(TEST_STAMP)

test: $(TEST_STAMP)
	$(PY) -m pytest -q -n auto --dist worksteal --durations=15

test-slow: venv
	$(PY) -m pytest -q -m slow

# The soak benchmark (docs/soak.md): 10^6 physics steps of random actions over random
# scenarios per limiter configuration (exact+guard, exact and seed without the guard); exits
# non-zero on a stroke violation or non-finite value with the guard on, or memory growth.
soak: venv
	$(VENV)/bin/washout-gym soak --physics-steps 1000000 --output results/soak.json

# TorchRL, Tianshou and the CleanRL-style script (docs/interop.md), beside the CPU torch.
test-interop: $(TEST_STAMP)
	$(PY) -m pytest -q tests/test_interop_torchrl.py tests/test_interop_tianshou.py \
	    tests/test_interop_cleanrl.py

# RLlib pins gymnasium 1.2.2, so it gets its own venv (torch==2.13.0 first: the CPU build);
# test-rllib runs the RLlib PPO test and then the whole default suite on that gymnasium.
RLLIB_VENV ?= .venv-rllib
RLLIB_STAMP := $(RLLIB_VENV)/.installed

$(RLLIB_STAMP): pyproject.toml
	$(PYTHON) -m venv $(RLLIB_VENV)
	echo '*' > $(RLLIB_VENV)/.gitignore
	$(RLLIB_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(RLLIB_VENV)/bin/python -m pip install --quiet torch==2.13.0
	$(RLLIB_VENV)/bin/python -m pip install --quiet -e '.[dev,rllib]'
	touch $(RLLIB_STAMP)

test-rllib: $(RLLIB_STAMP)
	$(RLLIB_VENV)/bin/python -m pytest -q -s -m rllib tests/test_interop_rllib.py
	$(RLLIB_VENV)/bin/python -m pytest -q

# mypy checks the installed package's names (washout_gym.envs, ...): a link tree under build/
# maps them onto the source folders, so every cross-module import is type-checked (an editable
# install's import hook is invisible to mypy).
lint: venv
	$(PY) -m ruff check .
	rm -rf build/mypy && mkdir -p build/mypy/washout_gym
	for p in envs agents train configs; do ln -s ../../../$$p build/mypy/washout_gym/$$p; done
	cd build/mypy && MYPYPATH=. ../../$(PY) -m mypy --config-file ../../pyproject.toml \
	    -p washout_gym.envs -p washout_gym.agents -p washout_gym.train

type: lint

bench: venv
	$(VENV)/bin/washout-gym benchmark core

# The first command of the README: scenario library, static tuning (small budget), a context
# agent on the shipped bank, the learned cue forecast of the causal MPC (the best learned line:
# fitted on the training split, about 30 s), evaluation of the anchors (still, reference,
# tuned, oracle), the context agent and the MPC with prediction: adaptive on the held-out
# split; prints the report's path and headline table. The oracle is taken from the committed
# docs/results/agents/oracle.json while it is up to date (else tuned, minutes).
demo: venv
	$(VENV)/bin/washout-gym scenarios build
	$(VENV)/bin/washout-gym experiment --tune-config tune/demo.yaml --context --forecast \
	    --seeds 0 --runs runs/demo --output results/demo \
	    --oracle-start docs/results/agents/tuned.json \
	    --oracle-cache docs/results/agents/oracle.json

# The documented experiment (docs/results/): on the held-out split, the anchors -- the still
# cab, the reference drive, the static vector tuned on the training split and the per-scenario
# oracle (reused from docs/results/agents/oracle.json while its keys match) -- beside the
# context agents (washout-gym fit-context on the shipped bank, seeds 0-2), PPO on the bank
# (train/ppo_context.yaml, seeds 0-2), the learner on the tuned-centred env
# (train/tuned_ppo_tilt.yaml, seeds 0-4), the closed-loop policy search (tune/policy.yaml, 30
# generations, seeds 0-2; both centred on this run's tuned vector) and the static Pareto front
# over the limit-use penalty (tune/spms.yaml's front:, each point a static agent front_w<W>;
# report.md's "Limit use" and "At matched limit use", front.csv, front.png), written with the
# agents it evaluated (docs/results/agents/, listed in docs/results/agents.txt).
experiment: venv
	$(VENV)/bin/washout-gym scenarios build
	$(VENV)/bin/washout-gym experiment --tune-config tune/spms.yaml --context --forecast \
	    --train-config train/ppo_context.yaml train/tuned_ppo_tilt.yaml \
	    --policy-config tune/policy.yaml --policy-generations 30 \
	    --centre-on-tuned tuned_ppo_tilt policy --config-seeds tuned_ppo_tilt=0,1,2,3,4 \
	    --seeds 0 1 2 --runs runs/experiment --output docs/results --no-progress

# Recordings flown in JSBSim that the library does not contain: the held-out aircraft types'
# flights (configs/recordings/heldout_types/, from heldout_types.yaml) and the shipped example
# (configs/recordings/example.csv, from example.yaml).
recordings: venv
	$(PY) -m washout_gym.train.scenarios.fly_recordings

clean:
	rm -rf $(VENV) build *.egg-info
