"""From a design to printable parts (`gripperopt fabricate`); see docs/fabrication.md."""
