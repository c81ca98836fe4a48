"""Reach layer: validated integration, reach sets (eq. 12), the W audit, error and inner input sets."""
