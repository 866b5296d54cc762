"""The systems the application runs: the paper's scenarios and their wiring (`scenarios`), contact
with the world (`contact`), imperfect networks on the link (`network`), and the SSP export."""
