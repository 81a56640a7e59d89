"""The paper's study: Cases 1-4, Extended Bifurcation Analysis, diagrams and figures."""
