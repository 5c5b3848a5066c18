"""Pieces of UWSim scene XML that several tests build their scenes from."""

# the project's underwater look (blackbox_recovery.xml's oceanState) and an 800x600 window
OCEAN_XML = """  <oceanState>
    <windx>1.0</windx><windy>1.0</windy><windSpeed>12</windSpeed><depth>1000</depth>
    <reflectionDamping>0.35</reflectionDamping><waveScale>1e-8</waveScale><isNotChoppy>0</isNotChoppy>
    <choppyFactor>-2.5</choppyFactor><crestFoamHeight>2.2</crestFoamHeight><oceanSurfaceHeight>0</oceanSurfaceHeight>
    <fog><density>0.1</density><color><r>0.017</r><g>0.027</g><b>0.079</b></color></fog>
    <color><r>0.017</r><g>0.027</g><b>0.079</b></color>
    <attenuation><r>0.015</r><g>0.0075</g><b>0.005</b></attenuation>
  </oceanState>
  <simParams><disableShaders>0</disableShaders><resw>800</resw><resh>600</resh></simParams>
"""
