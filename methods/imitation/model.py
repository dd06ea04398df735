"""One transformer policy for the imitation baselines, switched by settings rather than
copied: ACT (a CVAE over the action chunk) and the Tactile-VLA-style fusion policy (no
latent; a tactile-history token; separate motion and grip heads).

Observation tokens - proprioception, the camera's object estimate, optionally tactile and
image features - each get a linear embedding and a learned type embedding; a transformer
encoder mixes them; `chunk` learned queries read the result through a transformer decoder
and a head maps each query to one 7-D action. In ACT, a second encoder reads [CLS,
proprio, the true action chunk] in training and gives the latent's mean and log-variance;
at test time the latent is its prior mean, zero.
"""

from __future__ import annotations

import torch
from torch import nn

from methods.standardise import Standardise


class ImageEncoder(nn.Module):
    """A small CNN per camera image (3 x S x S, uint8 scaled to [0, 1]) -> one token."""

    def __init__(self, d_model: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(3, 16, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(32, 64, 3, stride=2, padding=1), nn.ReLU(),
            nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(64, d_model))

    def forward(self, images: torch.Tensor) -> torch.Tensor:  # (B, cams, 3, S, S)
        b, c = images.shape[:2]
        return self.net(images.flatten(0, 1)).view(b, c, -1)


def _encoder(d: int, heads: int, ff: int, layers: int, dropout: float) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(d, heads, ff, dropout, batch_first=True)
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


class ChunkPolicy(nn.Module):
    """Token dims: `vectors` maps each low-dimensional token's name to its width."""

    def __init__(self, vectors: dict[str, int], action_dim: int, chunk: int, d_model: int,
                 heads: int, ff: int, encoder_layers: int, decoder_layers: int,
                 dropout: float, cameras: int = 0, latent_dim: int = 0,
                 split_grip_head: bool = False) -> None:
        super().__init__()
        self.names = list(vectors)
        self.chunk, self.latent_dim, self.cameras = chunk, latent_dim, cameras
        self.norms = nn.ModuleDict({n: Standardise(w, unbiased=True) for n, w in vectors.items()})
        self.action_norm = Standardise(action_dim, unbiased=True)
        self.embed = nn.ModuleDict({n: nn.Linear(w, d_model) for n, w in vectors.items()})
        n_tokens = len(vectors) + cameras + (1 if latent_dim else 0)
        self.token_type = nn.Parameter(torch.zeros(n_tokens, d_model))
        self.images = ImageEncoder(d_model) if cameras else None
        self.encoder = _encoder(d_model, heads, ff, encoder_layers, dropout)
        dec = nn.TransformerDecoderLayer(d_model, heads, ff, dropout, batch_first=True)
        self.decoder = nn.TransformerDecoder(dec, decoder_layers)
        self.queries = nn.Parameter(torch.zeros(chunk, d_model))
        if split_grip_head:  # motion (6) and grip (1) from their own heads
            self.heads = nn.ModuleList([nn.Linear(d_model, action_dim - 1),
                                        nn.Linear(d_model, 1)])
        else:
            self.heads = nn.ModuleList([nn.Linear(d_model, action_dim)])
        if latent_dim:  # the CVAE's encoder over [CLS, proprio, actions]
            self.latent_in = nn.Linear(latent_dim, d_model)
            self.cvae_action = nn.Linear(action_dim, d_model)
            self.cvae_proprio = nn.Linear(vectors["proprio"], d_model)
            self.cvae_cls = nn.Parameter(torch.zeros(1, d_model))
            self.cvae_pos = nn.Parameter(torch.zeros(chunk + 2, d_model))
            self.cvae_encoder = _encoder(d_model, heads, ff, encoder_layers, dropout)
            self.latent_out = nn.Linear(d_model, 2 * latent_dim)
        for p in (self.token_type, self.queries):
            nn.init.normal_(p, std=0.02)

    def posterior(self, proprio: torch.Tensor, actions: torch.Tensor
                  ) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, log-variance) of the latent given the true (normalised) chunk."""
        b = actions.shape[0]
        tokens = torch.cat([self.cvae_cls.expand(b, 1, -1),
                            self.cvae_proprio(self.norms["proprio"](proprio))[:, None],
                            self.cvae_action(actions)], dim=1) + self.cvae_pos
        out = self.latent_out(self.cvae_encoder(tokens)[:, 0])
        return out[:, :self.latent_dim], out[:, self.latent_dim:]

    def forward(self, inputs: dict[str, torch.Tensor], latent: torch.Tensor | None = None
                ) -> torch.Tensor:
        """Normalised action chunk (B, chunk, action_dim)."""
        tokens = [self.embed[n](self.norms[n](inputs[n])) for n in self.names]
        b = tokens[0].shape[0]
        if self.latent_dim:
            z = latent if latent is not None else tokens[0].new_zeros(b, self.latent_dim)
            tokens.insert(0, self.latent_in(z))
        seq = torch.stack(tokens, dim=1)
        if self.images is not None:
            seq = torch.cat([seq, self.images(inputs["images"])], dim=1)
        memory = self.encoder(seq + self.token_type)
        out = self.decoder(self.queries.expand(b, -1, -1), memory)
        return torch.cat([h(out) for h in self.heads], dim=-1)
