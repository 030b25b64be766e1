"""The critic V_phi(x_t) of turn-level PPO: a separate VLM, initialised from the EPL checkpoint as the
actor is, with a scalar head on the hidden state of the last prompt position.

The paper's value function sees the state input alone (observation, instruction, interaction history),
never the response, so one forward over the turn's prompt gives V(x_t). The head starts at zero output
(zero weights and bias) so the critic's first estimates do not depend on a random head; the critic
warm-up fits it before the actor moves, by gradient steps or (`--critic-fit`) first by least squares.
Saved as the backbone's `save_pretrained` folder plus `value_head.safetensors`, so the backbone part
opens with plain transformers.

The backbone runs in its own dtype (bfloat16 for Qwen2.5-VL-3B on a GPU); the head is float32 and reads the
hidden state cast to float32. A value is a regression target of a few units that AdamW moves by small
steps: in bf16 (8 bits of mantissa) the head's weights and outputs would round those steps away, and the
advantages, returns and losses downstream are float32 anyway. The cast costs one (batch, hidden) copy.
"""
from __future__ import annotations

from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from trainer.run.lora import save_policy

HEAD_FILE = "value_head.safetensors"


class Critic(torch.nn.Module):
    def __init__(self, folder: str | Path, device: str = "cpu", freeze_vision: bool = False, dtype: str = "auto"):
        super().__init__()
        # The policy backend loads the folder exactly as the actor does (processor, ERA tokens, dtype).
        self.backbone = HFPolicy(HFPolicyConfig(model=str(folder), device=device, freeze_vision=freeze_vision,
                                                dtype=dtype))
        hidden = self.backbone.model.config.text_config.hidden_size
        self.head = torch.nn.Linear(hidden, 1).to(self.backbone.device)
        if (Path(folder) / HEAD_FILE).exists():
            self.load_head(folder)
        else:
            torch.nn.init.zeros_(self.head.weight)
            torch.nn.init.zeros_(self.head.bias)

    def load_head(self, folder: str | Path) -> None:
        self.head.load_state_dict(load_file(str(Path(folder) / HEAD_FILE), device=str(self.backbone.device)))

    def build_inputs(self, prompt):
        return self.backbone.build_inputs(prompt)

    def states(self, inputs) -> torch.Tensor:
        """The hidden state the head reads, one per row of ``inputs``: each row's last attended position
        (either padding side)."""
        hidden = self.backbone.model.model(**inputs).last_hidden_state
        mask = inputs["attention_mask"]
        last = mask.shape[1] - 1 - mask.flip(1).argmax(1)
        return hidden[torch.arange(hidden.shape[0], device=hidden.device), last].float()

    def forward(self, inputs) -> torch.Tensor:
        return self.head(self.states(inputs)).squeeze(-1)

    def value(self, prompt) -> torch.Tensor:
        return self(self.build_inputs(prompt))[0]

    @torch.no_grad()
    def fit_head(self, states: torch.Tensor, targets: torch.Tensor, ridge: float) -> None:
        """Set the head to the ridge least-squares fit of ``targets`` on ``states`` (one row per turn).

        The backbone's states share a large common component and differ little between turns, so gradient
        steps on a head that starts at zero fit them slowly, where one solve fits them at once (docs/results.md,
        "A least-squares critic at the high level"). The penalty acts on standardised states, so it does not
        depend on their scale; the solution is folded back into the head's weight and bias."""
        x, y = states.double(), targets.double()
        mean, std = x.mean(0), x.std(0) + 1e-6
        z = (x - mean) / std
        eye = torch.eye(z.shape[1], dtype=z.dtype, device=z.device)
        w = torch.linalg.solve(z.T @ z + ridge * eye, z.T @ (y - y.mean()))
        self.head.weight.copy_((w / std)[None].to(self.head.weight.dtype))
        self.head.bias.fill_((y.mean() - (mean / std) @ w).item())

    def token_values(self, prompt, token_ids) -> torch.Tensor:
        """The value before each response token (for the token- and bi-level estimators): the head on the
        positions from the last prompt token to the one before the last response token. The first is V(x_t)."""
        inputs = self.backbone.build_inputs(prompt, token_ids)
        hidden = self.backbone.model.model(**inputs).last_hidden_state[0, -len(token_ids) - 1:-1]
        return self.head(hidden.float()).squeeze(-1)

    def save_pretrained(self, out_dir: str | Path) -> None:
        save_policy(self.backbone, out_dir)   # with LoRA adapters merged in
        save_file({k: v.contiguous() for k, v in self.head.state_dict().items()}, str(Path(out_dir) / HEAD_FILE))
