"""SE(3) diffusion grasp fields (thesis Ch. 5): the Lie-group Gaussian and its denoising score
target, the grasp energy model SE(3)-DiF."""
