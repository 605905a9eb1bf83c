"""`mg train ...`: the RL agent (SB3, torchrl), stable-field and SE(3)-DiF trainers."""
