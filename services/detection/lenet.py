"""LeNet as the paper uses it: Caffe's LeNet with a 2-way softmax.

Caffe's examples/mnist/lenet_train_test.prototxt: conv 5x5 with 20 outputs, 2x2 max-pool
(stride 2), conv 5x5 with 50 outputs, 2x2 max-pool, inner product with 500 outputs and ReLU,
inner product with 2 outputs, softmax. No nonlinearity after the convolutions, as in Caffe.
Weights use Caffe's "xavier" filler (uniform, variance 1 / fan_in), biases start at 0.

Input: the uint8 grasp images divided by 255 (values in [0, 1], images.py).
"""

from __future__ import annotations

import math

import torch
from torch import nn


class LeNet(nn.Module):
    def __init__(self, channels: int, size: int = 60) -> None:
        super().__init__()
        self.channels = channels
        self.size = size
        self.conv1 = nn.Conv2d(channels, 20, 5)
        self.conv2 = nn.Conv2d(20, 50, 5)
        side = ((size - 4) // 2 - 4) // 2
        self.ip1 = nn.Linear(50 * side * side, 500)
        self.ip2 = nn.Linear(500, 2)
        self.pool = nn.MaxPool2d(2, 2)
        for layer in (self.conv1, self.conv2, self.ip1, self.ip2):
            fan_in = layer.weight[0].numel()
            bound = math.sqrt(3.0 / fan_in)
            nn.init.uniform_(layer.weight, -bound, bound)
            nn.init.zeros_(layer.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (N, 2) for images (N, C, size, size): uint8, or float already in [0, 1]."""
        if x.dtype == torch.uint8:
            x = x.float().div_(255.0)
        x = self.pool(self.conv1(x))
        x = self.pool(self.conv2(x))
        x = torch.relu(self.ip1(x.flatten(1)))
        return self.ip2(x)
