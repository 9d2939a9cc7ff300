"""PyBullet evaluation of policies against their datasets' IMK references."""
