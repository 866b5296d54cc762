"""The report and its figures: the paper's figures and the HTML report (`report`), the contact and
network sections, and the animated arm (`animate`, `animate_video`, `arm_motion`)."""
