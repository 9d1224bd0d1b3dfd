"""MRAC with smooth sliding-mode compensation (paper Sections III-IV) as CasADi expressions."""
