"""Test doubles that speak the real protocols: zero-cost workers for the scheduler, and a
whole robot stack (mock robot and bridge) on one machine."""
