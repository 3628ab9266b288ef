"""What runs report: the typed result contract, its assembly and physics checks, figures, a posed problem's verdicts, the paper's reported numbers and the convention audit."""
