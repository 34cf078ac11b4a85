"""The pipeline behind `seca generate`: load -> defaults -> rules -> audit gate -> render -> write."""
