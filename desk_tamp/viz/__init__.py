"""Pictures of desks, plans and rollouts (matplotlib, imported only when drawing)."""
