<?xml version="1.0"?>
<!-- A scenario without a timeline: examples/main_control.py drives it from Python. -->
<scenario scene="../scenes/blackbox_recovery.xml" duration="60" physicsRate="1000" controlRate="100"
          logRate="30" seed="1">
  <vehicle name="g500" gains="../robots/g500/body.yaml ../robots/arm/joints.yaml"
           controller="parallel" allocation="scale"/>
  <current x="0" y="0.1" z="0"/>
</scenario>
