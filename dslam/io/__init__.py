"""File formats of dslam's products (maps); the algorithmic core never imports this package."""
